"""Labelled interactions recorded on highway-env (`socialdrive intent record`), one episode at a
time; the cut, the columns and the choices are :mod:`socialdrive.sim.interactions`'.

The environment factory is a parameter (:data:`EnvFactory`): the default makes the
highway-env env; another backend only has to offer the Gymnasium API and
``unwrapped.frame_log()``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, feature_names
from socialdrive.features.frames import FRAME_COLUMNS_WITH_LC as FRAME_COLUMNS
from socialdrive.progress import Progress
from socialdrive.sim.config import make_config
from socialdrive.sim.episode_stats import EpisodeOutcome
from socialdrive.sim.episodes import run_episode
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.interactions import (
    CASE_COLUMNS,
    STREAM_CASE_COLUMNS,
    RecordResult,
    case_from_log,
    empty_series,
    series_from_log,
    stream_case,
)

#: ``config -> env``: makes the environment the episodes run in (one env for all episodes).
EnvFactory = Callable[[dict], Any]


def highway_env_factory(config: dict) -> Any:
    """The default backend: highway-env's `socialdrive/LaneChange-v0`."""
    import gymnasium as gym

    from socialdrive.sim.constants import ENV_ID

    return gym.make(ENV_ID, config=dict(config))


def _outcome_facts(o: EpisodeOutcome, scenario: Mapping[str, Any], j: int = 0) -> dict[str, Any]:
    return {"tv_ahead_at_end": o.tv_ahead_at_end, "merged_ahead_of_tv": o.merged_ahead_of_tv,
            "crashed": o.crashed, "success": o.success, "outcome": o.outcome,
            "tv_svo_deg": float(np.atleast_1d(scenario.get("tv_svo_deg", float("nan")))[j])}  # TV j's


def record_interactions(
    episodes: int,
    policy: str = "merge",
    seed: int = 0,
    config: Mapping[str, Any] | None = None,
    env_factory: EnvFactory = highway_env_factory,
    progress: bool | None = False,
    feature_set: str = DEFAULT_FEATURE_SET,
) -> RecordResult:
    """Run episodes ``seed .. seed + episodes - 1`` under a scripted policy; one case each.

    ``feature_set="paper+res"``: the frames also carry RES (`case_from_log`).

    Raises:
        ValueError: ``episodes < 1``, an unknown policy, or a bad config (naming the key).
    """
    check_bounds({"episodes": episodes}, {"episodes": POSITIVE_INTEGER})
    make_policy(policy)  # validates the name before the env is made
    extra = feature_names(feature_set, "feature_set")[len(feature_names(DEFAULT_FEATURE_SET)):]
    env = env_factory(dict(config or {}))
    is_stream = make_config(dict(config or {}))["tv_count"] > 1
    frames, cases, dropped, series = [], [], [], []
    seeds = range(seed, seed + episodes)
    bar = Progress(episodes, "intent record", enabled=progress)  # None: a bar on a terminal only
    for case_id, s in enumerate(seeds):
        outcome = run_episode(env, make_policy(policy, seed=s), seed=s)
        bar.update(1)
        log = pd.DataFrame(env.unwrapped.frame_log())
        stream: dict[str, Any] = {}
        label, j = outcome.tv_intention, 0
        if is_stream:  # the case's TV: the AV's new follower (`case_tv`)
            log, stream = stream_case(log)
            j = stream.get("case_tv", 0)
            label = env.unwrapped.tv_intentions[j]
        got = case_from_log(log, case_id, label, feature_set=feature_set)
        if got is None:
            dropped.append(s)
            continue
        rows, facts = got
        frames.append(rows)
        series.append(series_from_log(log, case_id, facts["start_frame"], facts["end_frame"]))
        cases.append({"case_id": case_id, "seed": s, "label": label, **facts,
                      "label_matches_outcome": label == facts["outcome_label"],
                      **_outcome_facts(outcome, env.unwrapped.scenario, j), **stream})
    bar.close()
    env.close()
    frame_df = (pd.concat(frames, ignore_index=True) if frames
                else pd.DataFrame({c: pd.Series(dtype="float64")
                                   for c in (*FRAME_COLUMNS, *extra)}))
    case_df = pd.DataFrame(cases, columns=list(STREAM_CASE_COLUMNS if is_stream else CASE_COLUMNS))
    series_df = pd.concat(series, ignore_index=True) if series else empty_series()
    return RecordResult(frame_df[[*FRAME_COLUMNS, *extra]], case_df, episodes, dropped,
                        series_df)
