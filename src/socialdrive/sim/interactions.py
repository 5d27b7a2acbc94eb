"""Labelled simulator interactions for the intention model (`socialdrive intent record`).

Each seeded episode of `socialdrive/LaneChange-v0` under a scripted policy becomes one case,
written in the frames-table format of `socialdrive ngsim cases --frames`
(:mod:`socialdrive.intent.frames_table`), so that `intent fit` and `intent evaluate` take it
unchanged.  The choices, mirrored on the NGSIM pipeline (docs/intention-model.md, "Simulator interactions"):

* **Label** = the TV's hidden intention, the env's ground truth ``info["tv_intention"]``;
  not the outcome.  The outcome is recorded beside it in the cases table
  (``outcome_label``: the NGSIM rule, passing if the TV's front is ahead of the AV's at the
  window's last frame; ``label_matches_outcome``; ``tv_ahead_at_end``,
  ``merged_ahead_of_tv``, ``crashed``, ...).
* **Frames** are the *simulation* frames (`frame_log()`, 10 Hz, 0.1 s apart like NGSIM's),
  not the 2 Hz policy steps.  ``frame`` is the frame's index in the episode (0 = reset).
* **Features** come from the registered features' ``trajectory`` functions
  (:mod:`socialdrive.features.evidence`, `features_from_log`), fed the longitudinal position
  ``x``, the scalar ``speed`` and highway-env's applied longitudinal ``acc`` of the AV and of
  the TV (and the TV's lane leader, for a feature that reads it).  ``speed`` (not ``vx``) because NGSIM's ``v_Vel``, which
  the NGSIM pipeline uses, is the speed along the trajectory; on this straight road they
  differ by the cosine of the heading (< 1 % during a lane change).
* **Window**: lane-change point = the first simulation frame whose AV lane index differs
  from frame 0's (highway-env's closest lane: the AV's centre has crossed the marking, the
  NGSIM rule's "first frame in the new lane"); the window is 30 frames before to 30 after,
  clipped to the episode.  Clipped windows are shorter than 61 frames, so the table also
  carries ``lc_frame`` (the reader's optional column): without it the reader would put the
  lane-change point at the middle of the frame range.
* Episodes with no lane change are dropped and counted (``RecordResult.dropped_seeds``).
* **A stream** (`tv_count` > 1): the case is the AV and the TV it merges in front of, the
  nearest TV behind it at the lane-change frame, or, if none is behind, the nearest ahead
  (:func:`case_tv`); the label is that TV's hidden intention, and the cases table says which
  TV it is (:data:`STREAM_CASE_COLUMNS`).  With one TV, always TV 0.

This module is the cut, shared by both backends' recorders: `record_interactions` in
:mod:`socialdrive.sim.highway.interactions` (episode by episode) and `record_batch_interactions`
in :mod:`socialdrive.sim.batch.interactions` (all episodes at once).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.atomic import atomic_write
from socialdrive.features.evidence import (
    LEADER_SERIES,
    RECORDED_SERIES,
    recorded_keys_of,
    trajectory_values,
)
from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, feature_names
from socialdrive.features.frames import CASE_HALF_WINDOW_FRAMES as HALF_WINDOW
from socialdrive.features.residual import lane_leader
from socialdrive.sim.constants import tv_roles

#: Columns of the cases table, one row per recorded case.
CASE_COLUMNS: tuple[str, ...] = (
    "case_id", "seed", "label", "lc_frame", "start_frame", "end_frame", "n_frames",
    "outcome_label", "label_matches_outcome", "tv_behind_at_start", "tv_ahead_at_end",
    "merged_ahead_of_tv", "crashed", "success", "outcome", "episode_frames", "tv_svo_deg",
)
#: A stream's cases table (`tv_count` > 1): also which TV the case is (`case_tv`) and whether it
#: is the AV's new follower (True) or, no TV being behind at the lane change, its new leader.
STREAM_CASE_COLUMNS: tuple[str, ...] = (*CASE_COLUMNS, "case_tv", "case_tv_is_follower")

#: Columns of the per-vehicle series table (`intent record --series`), the input of
#: `intent plot --series`: per (case_id, frame) of the frames table, the AV (``ego_*``) and the
#: case's TV (``tv_*``, the vehicle whose evidence the frames hold): longitudinal position ``x``
#: (m, along the road), speed ``v`` (m/s), applied longitudinal acceleration ``a`` (m/s^2) and
#: lateral position ``y`` (m, the simulator's: lane i's centre at 4 i).
SERIES_COLUMNS: tuple[str, ...] = (
    "case_id", "frame", "ego_x", "ego_v", "ego_a", "ego_y", "tv_x", "tv_v", "tv_a", "tv_y",
)
#: series column suffix -> frame-log field
_SERIES_FIELDS = {"x": "x", "v": "speed", "a": "acc", "y": "y"}


def series_from_log(log: pd.DataFrame, case_id: int, start: int, end: int) -> pd.DataFrame:
    """The :data:`SERIES_COLUMNS` rows of one case: frames ``start .. end`` (inclusive, the
    window of `case_from_log`) of a case's frame log (after `as_case_log`, so ``tv_*`` is the
    case's TV), ``ego`` = the AV's ``av_*`` columns.

    Raises:
        ValueError: the log lacks a column (naming it) or the window is outside the log.
    """
    need = [f"{r}_{f}" for r in ("av", "tv") for f in _SERIES_FIELDS.values()]
    missing = [c for c in need if c not in log.columns]
    if missing:
        raise ValueError(f"frame log lacks column(s) {missing} (needed for the series)")
    if not 0 <= start <= end < len(log):
        raise ValueError(f"window {start}..{end} outside the log's 0..{len(log) - 1}")
    n = end - start + 1
    out: dict[str, np.ndarray] = {"case_id": np.full(n, case_id, dtype=np.int64),
                                  "frame": np.arange(start, end + 1, dtype=np.int64)}
    for prefix, role in (("ego", "av"), ("tv", "tv")):
        for key, fld in _SERIES_FIELDS.items():
            out[f"{prefix}_{key}"] = log[f"{role}_{fld}"].to_numpy(dtype=np.float64)[start:end + 1]
    return pd.DataFrame(out, columns=list(SERIES_COLUMNS))


def empty_series() -> pd.DataFrame:
    """A series table without rows (no case recorded)."""
    return pd.DataFrame({c: pd.Series(dtype="int64" if c in ("case_id", "frame") else "float64")
                         for c in SERIES_COLUMNS})


def lane_change_frame(av_lane: np.ndarray) -> int | None:
    """Index of the first frame whose lane differs from frame 0's, or None if there is none."""
    lane = np.asarray(av_lane)
    moved = np.flatnonzero(lane != lane[0]) if lane.size else np.array([], dtype=int)
    return int(moved[0]) if moved.size else None


def interaction_window(n_frames: int, lc: int, half: int = HALF_WINDOW) -> tuple[int, int]:
    """(start, end), inclusive: ``lc - half .. lc + half`` clipped to ``0 .. n_frames - 1``."""
    if not 0 <= lc < n_frames:
        raise ValueError(f"lane-change frame {lc} outside the episode's 0..{n_frames - 1}")
    return max(0, lc - half), min(n_frames - 1, lc + half)


#: The roles whose `<role>_x, <role>_speed, <role>_lane` columns may be the TV's leader.
LEADER_ROLES: tuple[str, ...] = ("av", "fv")


#: recorded series (`features.evidence.KINEMATIC_SERIES`) -> its frame-log column
_LOG_COLUMNS = {"av_x": "av_x", "av_v": "av_speed", "av_a": "av_acc", "tv_x": "tv_x",
                "tv_v": "tv_speed", "tv_a": "tv_acc"}


def leader_from_log(w: pd.DataFrame) -> dict[str, np.ndarray]:
    """The TV's lane leader over a window of the frame log (`features.evidence.LEADER_SERIES`):
    the nearest vehicle strictly ahead of it in its lane, by lane index, among
    :data:`LEADER_ROLES` (and, in a stream, the other TVs: the case TV's leader may be the TV
    ahead of it)."""
    roles = (*LEADER_ROLES, *log_tv_roles(w)[1:])
    missing = [f"{r}_{k}" for r in roles for k in ("x", "speed", "lane")
               if f"{r}_{k}" not in w.columns] + [c for c in ("tv_lane",) if c not in w.columns]
    if missing:
        raise ValueError(f"frame log lacks column(s) {missing} (needed for the TV's lane "
                         f"leader)")
    others = {k: np.column_stack([w[f"{r}_{k}"].to_numpy() for r in roles])
              for k in ("x", "speed", "lane")}
    has, gap, lead_v = lane_leader(w["tv_x"].to_numpy(), w["tv_lane"].to_numpy(),
                                   others["x"], others["speed"], others["lane"])
    return dict(zip(LEADER_SERIES, (has, gap, lead_v), strict=True))


def recording_from_log(w: pd.DataFrame, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The recorded series `keys` (of `features.evidence.RECORDED_SERIES`) of a window of the
    frame log: the AV's and TV's ``x``, ``speed``, ``acc``, and the TV's lane leader
    (`leader_from_log`) when asked for."""
    unknown = [k for k in keys if k not in RECORDED_SERIES]
    if unknown:
        raise ValueError(f"a frame log records no series {unknown}; it has "
                         f"{list(RECORDED_SERIES)}")
    missing = [c for k, c in _LOG_COLUMNS.items() if k in keys and c not in w.columns]
    if missing:
        raise ValueError(f"frame log lacks column(s) {missing}")
    out = {k: w[c].to_numpy(dtype=np.float64) for k, c in _LOG_COLUMNS.items() if k in keys}
    if any(k in LEADER_SERIES for k in keys):
        out.update(leader_from_log(w))
    return out


def features_from_log(w: pd.DataFrame, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The evidence features `names` (registered, `features.evidence`) over a window of the
    frame log: each feature's ``trajectory`` on `recording_from_log`; the desired speed of a
    feature that needs one is the window's first speed."""
    return trajectory_values(names, recording_from_log(w, recorded_keys_of(names)), "frame log")


def log_tv_roles(log: pd.DataFrame) -> list[str]:
    """The TVs of a frame log in stream order (`constants.tv_roles`), as many as have their
    ``<role>_x`` columns there."""
    n = 1
    while f"{tv_roles(n + 1)[n]}_x" in log.columns:
        n += 1
    return tv_roles(n)


def case_tv(log: pd.DataFrame, lc: int) -> tuple[int, bool]:
    """(j, is_follower): which TV a stream's case is, at the lane-change frame `lc`.

    The TV the AV merges in front of, its new follower: the nearest TV behind the AV
    (``tv_x - av_x <= 0``; the first in stream order on ties); if none is behind (the AV merged
    behind them all), the nearest TV ahead, its new leader, which the AV let go by
    (``is_follower`` False).  With one TV this is always TV 0."""
    av_x = float(log["av_x"].iloc[lc])
    xs = np.array([float(log[f"{r}_x"].iloc[lc]) for r in log_tv_roles(log)])
    behind = xs - av_x <= 0
    if behind.any():
        return int(np.argmax(np.where(behind, xs, -np.inf))), True
    return int(np.argmin(xs)), False


def as_case_log(log: pd.DataFrame, j: int) -> pd.DataFrame:
    """The frame log with TV j's columns as ``tv_*`` (the case's TV) and TV 0's under TV j's
    role (``tv<j>_*``): every other TV stays a possible lane leader of the case's TV.  ``j = 0``: `log`."""
    if j == 0:
        return log
    role = tv_roles(j + 1)[j]
    swap = {}
    for col in log.columns:
        if col.startswith("tv_"):
            swap[col] = f"{role}_{col[3:]}"
        elif col.startswith(f"{role}_"):
            swap[col] = f"tv_{col[len(role) + 1:]}"
    return log.rename(columns=swap)


def stream_case(log: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A stream's frame log as the log of its case (`as_case_log` of `case_tv`) and the facts
    the cases table adds for a stream (``case_tv``, ``case_tv_is_follower``, and
    ``tv_ahead_at_end`` / ``merged_ahead_of_tv`` of the case's TV: at the episode's last frame,
    at the lane-change frame).  Without a lane change: the log unchanged, no facts."""
    lc = lane_change_frame(log["av_lane"].to_numpy())
    if lc is None:
        return log, {}
    j, follower = case_tv(log, lc)
    w = as_case_log(log, j)
    return w, {"case_tv": j, "case_tv_is_follower": follower,
               "tv_ahead_at_end": bool(w["tv_x"].iloc[-1] > w["av_x"].iloc[-1]),
               "merged_ahead_of_tv": follower}


def case_from_log(log: pd.DataFrame, case_id: int, label: str,
                  half: int = HALF_WINDOW, feature_set: str = DEFAULT_FEATURE_SET,
                  ) -> tuple[pd.DataFrame, dict[str, Any]] | None:
    """The frames rows and the window facts of one episode's frame log, or None without a
    lane change.  ``log`` has one row per simulation frame with ``av_x, av_speed, av_acc,
    av_lane, tv_x, tv_speed, tv_acc`` (the columns of ``LaneChangeEnv.frame_log()``), and for
    a feature set whose features read the TV's lane leader (``paper+res``) also ``tv_lane`` and
    the :data:`LEADER_ROLES`' ``x, speed, lane``: the rows then carry the set's features beyond
    the paper's (``RES``) after ``lc_frame``."""
    names = feature_names(feature_set, "feature_set")
    missing = [c for c in ("av_x", "av_speed", "av_acc", "av_lane", "tv_x", "tv_speed",
                           "tv_acc") if c not in log.columns]
    if missing:
        raise ValueError(f"frame log lacks column(s) {missing}")
    lc = lane_change_frame(log["av_lane"].to_numpy())
    if lc is None:
        return None
    start, end = interaction_window(len(log), lc, half)
    w = log.iloc[start:end + 1]
    feats = features_from_log(w, names)
    n = end - start + 1
    paper = feature_names(DEFAULT_FEATURE_SET)
    rows = pd.DataFrame({"case_id": np.full(n, case_id, dtype=np.int64),
                         "frame": np.arange(start, end + 1, dtype=np.int64),
                         "label": label, **{k: feats[k] for k in paper},
                         "lc_frame": np.full(n, lc, dtype=np.int64)})
    for name in names[len(paper):]:
        rows[name] = feats[name]
    av_x, tv_x = log["av_x"].to_numpy(), log["tv_x"].to_numpy()
    facts = {"lc_frame": lc, "start_frame": start, "end_frame": end, "n_frames": n,
             "outcome_label": "passing" if tv_x[end] > av_x[end] else "yielding",
             "tv_behind_at_start": bool(tv_x[start] < av_x[start]),
             "episode_frames": len(log)}
    return rows, facts


@dataclass
class RecordResult:
    """The frames table, the cases table, the seeds of the dropped episodes and the
    per-vehicle series of the cases."""

    frames: pd.DataFrame
    cases: pd.DataFrame
    episodes: int
    dropped_seeds: list[int] = field(default_factory=list)
    #: the per-vehicle series (:data:`SERIES_COLUMNS`), the same (case_id, frame) as `frames`
    series: pd.DataFrame = field(default_factory=empty_series)

    def summary(self) -> str:
        c = self.cases
        n_y = int((c["label"] == "yielding").sum()) if len(c) else 0
        agree = int((c["label"] == c["outcome_label"]).sum()) if len(c) else 0
        return "\n".join([
            f"episodes: {self.episodes}; dropped (no lane change): {len(self.dropped_seeds)}",
            f"cases: {len(c)} (yielding {n_y}, passing {len(c) - n_y}); frames: "
            f"{len(self.frames)}; clipped windows: {int((c['n_frames'] < 2 * HALF_WINDOW + 1).sum()) if len(c) else 0}",
            f"label (intention) equals the NGSIM outcome rule (TV behind at the window's end) "
            f"in {agree}/{len(c)} cases",
            *self._stream_lines(),
        ])

    def _stream_lines(self) -> list[str]:
        c = self.cases
        if "case_tv" not in c.columns:
            return []
        follower = int(c["case_tv_is_follower"].sum()) if len(c) else 0
        return [f"stream: the case's TV is the AV's new follower in {follower} cases, its new "
                f"leader (no TV behind at the lane change) in {len(c) - follower}"]


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Fail before a long run, not after: the folder of ``path`` can be made and written to,
    and ``path`` is not a folder.

    Raises:
        ValueError: naming the path and the reason.
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{p}: is a folder, need a file name")
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"cannot write {p}: {parent} is a file, not a folder")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot write {p}: {exc.strerror or exc}") from exc
    if not os.access(p.parent, os.W_OK):
        raise ValueError(f"cannot write {p}: folder {p.parent} is not writable")
    return p


def write_table(table: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """Write a table as CSV (no index), atomically."""
    return atomic_write(path, lambda tmp: table.to_csv(tmp, index=False))
