"""Lane-change conflict cases (paper Section V), from a :class:`TrajectoryStore`.

Steps (paper Section V-B), with the choices the paper leaves open:

1. **Main lanes, no motorcycles or trucks.**  The ego's old and new lanes are in 1-5 and
   the ego's v_Class is not 1 (motorcycle) or 3 (truck).  Rows in lanes 6-8 are not deleted
   (deleting them would cut trajectories); a lane change only counts between main lanes.
2. **Lane changes** to an adjacent lane by the stable-run rule of :mod:`.lanes`.
3. **Has a leader**: at the initiation frame the ego's ``Preceding`` is not 0 and that
   vehicle has a row at that frame in the file (the sample names a few leaders, e.g. 234,
   that are not in it).
4. **Window**: lane-change point = first frame in the target lane; initiation 30 frames
   before, completion 30 after: 61 frames per case (the paper's 976 frames / 16 cases).
5. **Conflicting vehicle**: the nearest vehicle behind the ego in the target lane at the
   initiation frame (largest ``y`` below the ego's; ``y`` is the front bumper), of any
   class.  It *could conflict* when, both keeping their speeds from initiation, the bumper
   gap (ego's rear to its front) would at some moment before completion (6 s) fall below
   its desired minimum gap ``jam_gap_m + min_time_gap_s * v_tv`` (2 m + 1 s; IDM's
   ``s0 + v T`` without the dynamic term).  The case is dropped when that nearest vehicle is
   a motorcycle or truck (the paper excludes them; the vehicle behind it is shielded, not
   in conflict), when it is not observed in the target lane on every frame of the window,
   or when its own ``Preceding``/``Space_Headway`` show a vehicle missing from the file
   between it and the ego (the sample lacks vehicles with ID > 233).
6. **Label**: ``passing`` when the conflicting vehicle's front is ahead of the ego's
   (larger ``y``) at the completion frame, else ``yielding``.

Every detected lane change that does not become a case is kept in the rejection table
with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from socialdrive.features.frames import CASE_HALF_WINDOW_FRAMES, FRAME_DT_S
from socialdrive.ngsim.lanes import LaneChange, LaneChangeRule, find_lane_changes
from socialdrive.ngsim.store import TrajectoryStore

YIELDING = "yielding"
PASSING = "passing"

# Rejection reasons (the ``reason`` column of the rejection table).
R_LANES = "lane outside 1-5"
R_EGO_CLASS = "ego is a motorcycle or truck"
R_WINDOW = "window leaves the ego's lane change"
R_NO_LEADER = "no leader"
R_LEADER_MISSING = "leader not in file"
R_NO_FOLLOWER = "no vehicle behind in target lane"
R_CONFLICT_CLASS = "conflicting vehicle is a motorcycle or truck"
R_HIDDEN = "unseen vehicle between ego and follower"
R_NO_CONFLICT = "no potential conflict"
R_UNOBSERVED = "conflicting vehicle not observed over the window"
R_LEAVES_LANE = "conflicting vehicle leaves the target lane"

CASE_COLUMNS: tuple[str, ...] = (
    "case_id", "recording", "ego_id", "conflict_id", "leader_id", "from_lane", "to_lane",
    "lc_frame", "start_frame", "end_frame", "label", "gap_m", "closing_speed_mps",
    "ego_v_mps", "conflict_v_mps", "flicker_frames",
)
REJECT_COLUMNS: tuple[str, ...] = (
    "recording", "ego_id", "lc_frame", "from_lane", "to_lane", "conflict_id", "reason",
)


@dataclass(frozen=True)
class CaseRule:
    """The choices of Section V the paper leaves open (see the module docstring)."""

    half_window_frames: int = CASE_HALF_WINDOW_FRAMES
    main_lanes: frozenset[int] = frozenset({1, 2, 3, 4, 5})
    excluded_classes: frozenset[int] = frozenset({1, 3})
    min_time_gap_s: float = 1.0
    jam_gap_m: float = 2.0
    lane_change: LaneChangeRule = field(default_factory=LaneChangeRule)

    @property
    def horizon_s(self) -> float:
        """Initiation to completion (s)."""
        return 2 * self.half_window_frames * FRAME_DT_S


@dataclass
class CaseTables:
    """Cases (one row each) and rejected lane changes (with reason)."""

    cases: pd.DataFrame
    rejected: pd.DataFrame

    def counts(self) -> dict[str, int]:
        """``{"cases", "yielding", "passing"}`` counts."""
        labels = self.cases["label"].value_counts()
        return {"cases": len(self.cases), YIELDING: int(labels.get(YIELDING, 0)),
                PASSING: int(labels.get(PASSING, 0))}


@dataclass
class _Candidate:
    """A lane change being checked; ``reason`` set when it is rejected."""

    recording: int
    ego_id: int
    change: LaneChange
    lc_frame: int
    conflict_id: int = 0
    reason: str = ""
    record: dict[str, object] = field(default_factory=dict)


def could_conflict(gap_m: float, ego_v: float, tv_v: float, rule: CaseRule) -> bool:
    """Could the follower conflict with the ego's lane change?

    Both keep their speeds from initiation for ``rule.horizon_s`` (6 s, to completion); the
    bumper gap ``gap_m`` (ego's rear to the follower's front, negative when they overlap)
    then changes linearly, so its minimum is at one end.  The follower could conflict when
    that minimum is below its desired minimum gap ``jam_gap_m + min_time_gap_s * tv_v``.
    """
    closing = tv_v - ego_v
    min_gap = min(gap_m, gap_m - closing * rule.horizon_s)
    return min_gap < rule.jam_gap_m + rule.min_time_gap_s * max(tv_v, 0.0)


def _leader_ok(store: TrajectoryStore, c: _Candidate, r_init: int) -> bool:
    leader = int(store["preceding"][r_init])
    if leader == 0:
        c.reason = R_NO_LEADER
        return False
    if store.row(c.recording, leader, int(store["frame"][r_init])) is None:
        c.reason = R_LEADER_MISSING
        return False
    c.record["leader_id"] = leader
    return True


def _nearest_behind(store: TrajectoryStore, c: _Candidate, r_init: int) -> int | None:
    """Row of the nearest vehicle behind the ego in the target lane at initiation."""
    frame = int(store["frame"][r_init])
    rows = store.rows_at(c.recording, frame)
    y_ego = store["y"][r_init]
    rows = rows[(store["lane"][rows] == c.change.to_lane) & (store["y"][rows] < y_ego)]
    if len(rows) == 0:
        c.reason = R_NO_FOLLOWER
        return None
    return int(rows[np.argmax(store["y"][rows])])


def _hidden_vehicle_between(store: TrajectoryStore, c: _Candidate, r_tv: int,
                            r_init: int) -> bool:
    """The TV's own leader is missing from the file and may sit between TV and ego."""
    leader = int(store["preceding"][r_tv])
    if leader == 0 or store.row(c.recording, leader, int(store["frame"][r_tv])) is not None:
        return False
    headway = float(store["space_headway"][r_tv])
    return headway <= 0 or store["y"][r_tv] + headway < store["y"][r_init]


def _conflict_window(store: TrajectoryStore, c: _Candidate, tv: int, rule: CaseRule
                     ) -> tuple[int, int] | None:
    """TV's rows at initiation and completion when it is seen, in lane, on every frame."""
    start = c.lc_frame - rule.half_window_frames
    end = c.lc_frame + rule.half_window_frames
    r0, r1 = store.row(c.recording, tv, start), store.row(c.recording, tv, end)
    seg = store["segment"]
    if r0 is None or r1 is None or seg[r0] != seg[r1]:
        c.reason = R_UNOBSERVED
        return None
    if not np.all(store["lane"][r0:r1 + 1] == c.change.to_lane):
        c.reason = R_LEAVES_LANE
        return None
    return r0, r1


def _ego_window(store: TrajectoryStore, c: _Candidate, rule: CaseRule) -> tuple[int, int] | None:
    """Ego rows at initiation and completion, in lanes A and B and one segment."""
    h = rule.half_window_frames
    r_lc = c.change.row
    r0, r1 = r_lc - h, r_lc + h
    seg, lane = store["segment"], store["lane"]
    if (r0 < 0 or r1 >= len(store) or seg[r0] != seg[r_lc] or seg[r1] != seg[r_lc]
            or not np.all(lane[r0:r_lc] == c.change.from_lane)
            or not set(lane[r_lc:r1 + 1].tolist()) <= {c.change.from_lane, c.change.to_lane}
            or lane[r1] != c.change.to_lane):
        c.reason = R_WINDOW
        return None
    return r0, r1


def _check(store: TrajectoryStore, c: _Candidate, rule: CaseRule) -> None:
    """Run the steps of the module docstring; fill ``c.record`` or ``c.reason``."""
    if not {c.change.from_lane, c.change.to_lane} <= rule.main_lanes:
        c.reason = R_LANES
        return
    if int(store["v_class"][c.change.row]) in rule.excluded_classes:
        c.reason = R_EGO_CLASS
        return
    ego = _ego_window(store, c, rule)
    if ego is None or not _leader_ok(store, c, ego[0]):
        return
    r_init, r_end = ego
    r_tv = _nearest_behind(store, c, r_init)
    if r_tv is None:
        return
    c.conflict_id = int(store["vehicle_id"][r_tv])
    if int(store["v_class"][r_tv]) in rule.excluded_classes:
        c.reason = R_CONFLICT_CLASS
        return
    if _hidden_vehicle_between(store, c, r_tv, r_init):
        c.reason = R_HIDDEN
        return
    y, v, length = store["y"], store["v"], store["length"]
    gap = float(y[r_init] - length[r_init] - y[r_tv])
    ego_v, tv_v = float(v[r_init]), float(v[r_tv])
    if not could_conflict(gap, ego_v, tv_v, rule):
        c.reason = R_NO_CONFLICT
        return
    tv_rows = _conflict_window(store, c, c.conflict_id, rule)
    if tv_rows is None:
        return
    label = PASSING if y[tv_rows[1]] > y[r_end] else YIELDING
    h = rule.half_window_frames
    c.record.update(
        recording=int(store.recordings[c.recording]), ego_id=c.ego_id,
        conflict_id=c.conflict_id, from_lane=c.change.from_lane, to_lane=c.change.to_lane,
        lc_frame=c.lc_frame, start_frame=c.lc_frame - h, end_frame=c.lc_frame + h,
        label=label, gap_m=round(gap, 3), closing_speed_mps=round(tv_v - ego_v, 3),
        ego_v_mps=round(ego_v, 3), conflict_v_mps=round(tv_v, 3),
        flicker_frames=c.change.flicker_frames, ego_store_row=r_init, tv_store_row=tv_rows[0])


def extract_cases(store: TrajectoryStore, rule: CaseRule | None = None) -> CaseTables:
    """All lane-change conflict cases of a store, and the rejected lane changes.

    Cases are numbered (``case_id`` 0, 1, ...) in order of recording, ego and frame.  The
    cases table also holds the helper columns ``ego_store_row`` and ``tv_store_row`` (store rows at
    initiation) used by :func:`socialdrive.ngsim.frame_features.case_frames`.
    """
    rule = rule or CaseRule()
    changes = find_lane_changes(store["lane"], store["segment"], rule.lane_change)
    records, rejected = [], []
    for change in changes:
        c = _Candidate(recording=int(store["recording"][change.row]),
                       ego_id=int(store["vehicle_id"][change.row]), change=change,
                       lc_frame=int(store["frame"][change.row]))
        _check(store, c, rule)
        if c.reason:
            rejected.append({
                "recording": int(store.recordings[c.recording]), "ego_id": c.ego_id,
                "lc_frame": c.lc_frame, "from_lane": change.from_lane,
                "to_lane": change.to_lane, "conflict_id": c.conflict_id, "reason": c.reason})
        else:
            records.append(c.record)
    cases = pd.DataFrame(records, columns=[*CASE_COLUMNS[1:], "ego_store_row", "tv_store_row"])
    cases.insert(0, "case_id", np.arange(len(cases), dtype=np.int64))
    return CaseTables(cases=cases, rejected=pd.DataFrame(rejected, columns=REJECT_COLUMNS))
