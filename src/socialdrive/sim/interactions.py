"""Labelled simulator interactions for the intention model (`socialdrive intent record`).

Each seeded episode of `socialdrive/LaneChange-v0` under a scripted policy becomes one case,
written in the frames-table format of `socialdrive ngsim cases --frames`
(:mod:`socialdrive.intent.frames_table`), so that `intent fit` and `intent evaluate` take it
unchanged.  The choices, mirrored on the NGSIM pipeline (docs/DESIGN.md, section 3):

* **Label** = the TV's hidden intention, the env's ground truth ``info["tv_intention"]``;
  not the outcome.  The outcome is recorded beside it in the cases table
  (``outcome_label``: the NGSIM rule, passing if the TV's front is ahead of the AV's at the
  window's last frame; ``label_matches_outcome``; ``tv_ahead_at_end``,
  ``merged_ahead_of_tv``, ``crashed``, ...).
* **Frames** are the *simulation* frames (`frame_log()`, 10 Hz, 0.1 s apart like NGSIM's),
  not the 2 Hz policy steps.  ``frame`` is the frame's index in the episode (0 = reset).
* **Features** come from :func:`socialdrive.intent.features.interaction_features`, fed the
  longitudinal position ``x``, the scalar ``speed`` and highway-env's applied longitudinal
  ``acc`` of the AV and of the TV.  ``speed`` (not ``vx``) because NGSIM's ``v_Vel``, which
  the NGSIM pipeline uses, is the speed along the trajectory; on this straight road they
  differ by the cosine of the heading (< 1 % during a lane change).
* **Window**: lane-change point = the first simulation frame whose AV lane index differs
  from frame 0's (highway-env's closest lane: the AV's centre has crossed the marking, the
  NGSIM rule's "first frame in the new lane"); the window is 30 frames before to 30 after,
  clipped to the episode.  Clipped windows are shorter than 61 frames, so the table also
  carries ``lc_frame`` (the reader's optional column): without it the reader would put the
  lane-change point at the middle of the frame range.
* Episodes with no lane change are dropped and counted (``RecordResult.dropped_seeds``).

The environment factory is a parameter (:data:`EnvFactory`): the default makes the
highway-env env; another backend only has to offer the Gymnasium API and
``unwrapped.frame_log()``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from socialdrive.atomic import atomic_write
from socialdrive.intent.features import FEATURES, interaction_features
from socialdrive.sim.episodes import run_episode
from socialdrive.sim.policies import make_policy
from socialdrive.sim.recorder import EpisodeOutcome

#: Frames before and after the lane-change point (the NGSIM cases' 30 + 1 + 30).
HALF_WINDOW = 30

#: Columns of the frames table: the NGSIM frames table's, plus the lane-change point.
FRAME_COLUMNS: tuple[str, ...] = ("case_id", "frame", "label", *FEATURES, "lc_frame")

#: Columns of the cases table, one row per recorded case.
CASE_COLUMNS: tuple[str, ...] = (
    "case_id", "seed", "label", "lc_frame", "start_frame", "end_frame", "n_frames",
    "outcome_label", "label_matches_outcome", "tv_behind_at_start", "tv_ahead_at_end",
    "merged_ahead_of_tv", "crashed", "success", "outcome", "episode_frames", "tv_svo_deg",
)

#: ``config -> env``: makes the environment the episodes run in (one env for all episodes).
EnvFactory = Callable[[dict], Any]


def highway_env_factory(config: dict) -> Any:
    """The default backend: highway-env's `socialdrive/LaneChange-v0`."""
    import gymnasium as gym

    import socialdrive  # noqa: F401  (registers the environment)
    from socialdrive.sim.env import ENV_ID

    return gym.make(ENV_ID, config=dict(config))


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


def case_from_log(log: pd.DataFrame, case_id: int, label: str,
                  half: int = HALF_WINDOW) -> tuple[pd.DataFrame, dict[str, Any]] | None:
    """The frames rows and the window facts of one episode's frame log, or None without a
    lane change.  ``log`` has one row per simulation frame with ``av_x, av_speed, av_acc,
    av_lane, tv_x, tv_speed, tv_acc`` (the columns of ``LaneChangeEnv.frame_log()``)."""
    missing = [c for c in ("av_x", "av_speed", "av_acc", "av_lane", "tv_x", "tv_speed",
                           "tv_acc") if c not in log.columns]
    if missing:
        raise ValueError(f"frame log lacks column(s) {missing}")
    lc = lane_change_frame(log["av_lane"].to_numpy())
    if lc is None:
        return None
    start, end = interaction_window(len(log), lc, half)
    w = log.iloc[start:end + 1]
    feats = interaction_features(
        av_x=w["av_x"], av_v=w["av_speed"], av_a=w["av_acc"],
        tv_x=w["tv_x"], tv_v=w["tv_speed"], tv_a=w["tv_acc"])
    n = end - start + 1
    rows = pd.DataFrame({"case_id": np.full(n, case_id, dtype=np.int64),
                         "frame": np.arange(start, end + 1, dtype=np.int64),
                         "label": label, **{k: feats[k] for k in FEATURES},
                         "lc_frame": np.full(n, lc, dtype=np.int64)})
    av_x, tv_x = log["av_x"].to_numpy(), log["tv_x"].to_numpy()
    facts = {"lc_frame": lc, "start_frame": start, "end_frame": end, "n_frames": n,
             "outcome_label": "passing" if tv_x[end] > av_x[end] else "yielding",
             "tv_behind_at_start": bool(tv_x[start] < av_x[start]),
             "episode_frames": len(log)}
    return rows, facts


@dataclass
class RecordResult:
    """The frames table, the cases table and the seeds of the dropped episodes."""

    frames: pd.DataFrame
    cases: pd.DataFrame
    episodes: int
    dropped_seeds: list[int] = field(default_factory=list)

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
        ])


def _outcome_facts(o: EpisodeOutcome, scenario: Mapping[str, Any]) -> dict[str, Any]:
    return {"tv_ahead_at_end": o.tv_ahead_at_end, "merged_ahead_of_tv": o.merged_ahead_of_tv,
            "crashed": o.crashed, "success": o.success, "outcome": o.outcome,
            "tv_svo_deg": float(scenario.get("tv_svo_deg", float("nan")))}


def record_interactions(
    episodes: int,
    policy: str = "merge",
    seed: int = 0,
    config: Mapping[str, Any] | None = None,
    env_factory: EnvFactory = highway_env_factory,
    progress: bool | None = False,
) -> RecordResult:
    """Run episodes ``seed .. seed + episodes - 1`` under a scripted policy; one case each.

    Raises:
        ValueError: ``episodes < 1``, an unknown policy, or a bad config (naming the key).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int | np.integer) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    make_policy(policy)  # validates the name before the env is made
    env = env_factory(dict(config or {}))
    frames, cases, dropped = [], [], []
    seeds = range(seed, seed + episodes)
    disable = None if progress is None else not progress  # None: a bar only on a terminal
    for case_id, s in enumerate(tqdm(seeds, desc="episodes", unit="ep", disable=disable,
                                     leave=False)):
        outcome = run_episode(env, make_policy(policy, seed=s), seed=s)
        log = pd.DataFrame(env.unwrapped.frame_log())
        got = case_from_log(log, case_id, outcome.tv_intention)
        if got is None:
            dropped.append(s)
            continue
        rows, facts = got
        frames.append(rows)
        cases.append({"case_id": case_id, "seed": s, "label": outcome.tv_intention, **facts,
                      "label_matches_outcome": outcome.tv_intention == facts["outcome_label"],
                      **_outcome_facts(outcome, env.unwrapped.scenario)})
    env.close()
    frame_df = (pd.concat(frames, ignore_index=True) if frames
                else pd.DataFrame({c: pd.Series(dtype="float64") for c in FRAME_COLUMNS}))
    case_df = pd.DataFrame(cases, columns=list(CASE_COLUMNS))
    return RecordResult(frame_df[list(FRAME_COLUMNS)], case_df, episodes, dropped)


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
