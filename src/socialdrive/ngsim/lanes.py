"""Lane changes from NGSIM's raw, noisy Lane_ID: the stable-run rule.

NGSIM's Lane_ID flips back and forth for a few frames while a vehicle's front centre is
near a lane marking (vehicle 6 of the US-101 sample: lane 6 for 57 frames, then
5, 5, 5, 6, then 5 for good).  A raw change of Lane_ID is therefore not a lane change.

**Rule.**  Split each gap-free trajectory segment into *runs* of equal Lane_ID.  A run is
*stable* when it lasts at least ``min_stay_frames`` (30 frames = 3 s).  A lane change from
lane A to lane B happens between two consecutive stable runs of one segment when

* B is adjacent to A (``|A - B| == 1``),
* the frames between them (the *flicker zone*: short runs only) last at most
  ``max_flicker_frames`` (10 frames = 1 s) and hold only lanes A and B.

Its **lane-change point** is the first frame in lane B after the stable run in lane A,
i.e. the first crossing of the lane marking, the midpoint of the manoeuvre in the paper's
sense.  Because the A run lasts at least 30 frames, the initiation frame (30 before) is in
lane A; because the flicker zone is at most 10 frames and the B run at least 30, the
completion frame (30 after) is in lane B.

A stable run followed, after flicker, by a stable run of the *same* lane is no change;
two changes in quick succession (a middle lane held for less than 3 s) are no change either
(the middle run is not stable, and the outer lanes are not adjacent): their 6-s windows
would overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LaneChangeRule:
    """Parameters of the stable-run rule (frames of 0.1 s)."""

    min_stay_frames: int = 30
    max_flicker_frames: int = 10

    def __post_init__(self) -> None:
        if self.min_stay_frames < 1 or self.max_flicker_frames < 0:
            raise ValueError(f"bad lane-change rule {self}: min_stay_frames >= 1 and "
                             "max_flicker_frames >= 0 required")


@dataclass(frozen=True)
class LaneChange:
    """One lane change found by the rule.

    Attributes:
        row: index (into the arrays given) of the lane-change point.
        from_lane, to_lane: lanes A and B.
        flicker_frames: length of the flicker zone (0 for a clean change).
    """

    row: int
    from_lane: int
    to_lane: int
    flicker_frames: int


@dataclass(frozen=True)
class LaneRuns:
    """Runs of equal lane within segments: ``start`` (incl.), ``end`` (excl.), lane, segment."""

    start: np.ndarray
    end: np.ndarray
    lane: np.ndarray
    segment: np.ndarray

    @property
    def length(self) -> np.ndarray:
        return self.end - self.start


def lane_runs(lane: np.ndarray, segment: np.ndarray) -> LaneRuns:
    """Run-length encode ``lane`` within segments (arrays in row order)."""
    n = len(lane)
    if n == 0:
        empty = np.zeros(0, dtype=np.int64)
        return LaneRuns(empty, empty, empty, empty)
    new = np.r_[True, (lane[1:] != lane[:-1]) | (segment[1:] != segment[:-1])]
    start = np.flatnonzero(new)
    end = np.r_[start[1:], n]
    return LaneRuns(start, end, lane[start].astype(np.int64), segment[start].astype(np.int64))


def find_lane_changes(
    lane: np.ndarray, segment: np.ndarray, rule: LaneChangeRule | None = None
) -> list[LaneChange]:
    """All lane changes by the stable-run rule.

    Args:
        lane: Lane_ID per row, rows sorted by vehicle and frame.
        segment: gap-free segment id per row (see
            :func:`~socialdrive.ngsim.validate.segment_ids`); runs never cross segments.
        rule: parameters (default :class:`LaneChangeRule`).

    Returns:
        Lane changes in row order.
    """
    rule = rule or LaneChangeRule()
    runs = lane_runs(np.asarray(lane), np.asarray(segment))
    stable = np.flatnonzero(runs.length >= rule.min_stay_frames)
    changes: list[LaneChange] = []
    for i, j in zip(stable[:-1].tolist(), stable[1:].tolist(), strict=True):
        a, b = int(runs.lane[i]), int(runs.lane[j])
        if runs.segment[i] != runs.segment[j] or abs(a - b) != 1:
            continue
        zone = int(runs.start[j] - runs.end[i])
        if zone > rule.max_flicker_frames:
            continue
        if not set(runs.lane[i + 1:j].tolist()) <= {a, b}:
            continue
        changes.append(LaneChange(row=int(runs.end[i]), from_lane=a, to_lane=b,
                                  flicker_frames=zone))
    return changes
