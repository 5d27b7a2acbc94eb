"""Labelled interactions from the batch backend, cut exactly as on the highway-env backend.

All episodes run at once; each episode's per-frame log (the `LaneChangeEnv.frame_log()` columns
the cut needs) goes through the same `socialdrive.sim.interactions.case_from_log`, so the
window (30 frames each side of the frame where the AV's lane first changes), the features, the
label (the TV's hidden intention) and the cases table are those of `intent record` on
highway-env. Episode i draws its scenario from the stream `default_rng(seed + i)`
(`EnvStreams`), so the cases table's `seed` is that stream's seed on this backend.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, feature_names
from socialdrive.features.frames import FRAME_COLUMNS_WITH_LC as FRAME_COLUMNS
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.constants import AV, FV, TV, tv_roles
from socialdrive.sim.episode_stats import EpisodeOutcome, RecordEpisodes
from socialdrive.sim.interactions import (
    CASE_COLUMNS,
    STREAM_CASE_COLUMNS,
    RecordResult,
    case_from_log,
    empty_series,
    series_from_log,
    stream_case,
)

_LOG_FIELDS = ("x", "y", "speed", "acc", "lane")


def _frame(s) -> dict[str, np.ndarray]:
    return {"x": s.x.copy(), "y": s.y.copy(), "speed": s.v.copy(), "acc": s.acc.copy(),
            "lane": s.lane.copy()}


def record_batch_interactions(episodes: int, policy: str = "merge", seed: int = 0,
                              config: Mapping[str, Any] | None = None,
                              feature_set: str = DEFAULT_FEATURE_SET) -> RecordResult:
    """`episodes` batch episodes under a scripted policy; one case per lane change.

    ``feature_set="paper+res"``: the frames also carry RES (`case_from_log`)."""
    check_bounds({"episodes": episodes}, {"episodes": POSITIVE_INTEGER})
    extra = feature_names(feature_set, "feature_set")[len(feature_names(DEFAULT_FEATURE_SET)):]
    act = make_batch_policy(policy, seed=np.random.SeedSequence([seed, 1]))
    env = RecordEpisodes(BatchVectorEnv(episodes, config, seed=seed))  # env i: stream seed + i
    env.reset()
    sim = env.unwrapped.sim
    svos = sim.svos.copy()  # the first episodes' (an autoreset draws the next ones)
    intentions = sim.intentions.copy()
    k = sim.tv_count
    roles = (("av", AV), ("fv", FV), *((r, TV + j) for j, r in enumerate(tv_roles(k))))
    sim.record = True
    frames = [_frame(sim.state)]
    n_frames = np.zeros(episodes, dtype=np.int64)
    outcomes: list[EpisodeOutcome | None] = [None] * episodes
    left = episodes
    while left:  # each env's first episode is a case
        env.step(act(sim))
        for rec in sim.frame_records:
            frames.append({k: rec[k] for k in _LOG_FIELDS})
        for i, outcome in env.finished:
            if outcomes[i] is None:
                outcomes[i], n_frames[i] = outcome, len(frames)
                left -= 1
    stack = {f: np.stack([fr[f] for fr in frames]) for f in _LOG_FIELDS}  # (T, N, V)
    out_frames, cases, dropped, series = [], [], [], []
    for i in range(episodes):
        t = slice(0, int(n_frames[i]))
        log = pd.DataFrame({f"{role}_{f}": stack[f][t, i, v] for role, v in roles
                            for f in _LOG_FIELDS})
        o = outcomes[i]
        label, j, stream = o.tv_intention, 0, {}
        if k > 1:  # the case's TV: the AV's new follower (`case_tv`)
            log, stream = stream_case(log)
            j = stream.get("case_tv", 0)
            label = str(intentions[i, j])
        got = case_from_log(log, i, label, feature_set=feature_set)
        if got is None:
            dropped.append(seed + i)
            continue
        rows_i, facts = got
        out_frames.append(rows_i)
        series.append(series_from_log(log, i, facts["start_frame"], facts["end_frame"]))
        cases.append({"case_id": i, "seed": seed + i, "label": label, **facts,
                      "label_matches_outcome": label == facts["outcome_label"],
                      "tv_ahead_at_end": o.tv_ahead_at_end,
                      "merged_ahead_of_tv": o.merged_ahead_of_tv, "crashed": o.crashed,
                      "success": o.success, "outcome": o.outcome,
                      "tv_svo_deg": float(svos[i, j]), **stream})
    frame_df = (pd.concat(out_frames, ignore_index=True) if out_frames
                else pd.DataFrame({c: pd.Series(dtype="float64")
                                   for c in (*FRAME_COLUMNS, *extra)}))
    columns = STREAM_CASE_COLUMNS if k > 1 else CASE_COLUMNS
    series_df = pd.concat(series, ignore_index=True) if series else empty_series()
    return RecordResult(frame_df[[*FRAME_COLUMNS, *extra]],
                        pd.DataFrame(cases, columns=list(columns)), episodes, dropped, series_df)
