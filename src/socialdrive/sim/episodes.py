"""Play whole episodes of the lane-change environment (one Gymnasium env) under a policy."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from socialdrive.sim.episode_stats import EpisodeOutcome, EpisodeRecorder, single_env_infos


def run_episode(env, policy: Callable, seed: int | None = None) -> EpisodeOutcome:
    """Play one episode of `env` (a Gymnasium env, wrapped or not) with `policy(unwrapped, obs)`;
    its outcome as the episode recorder counts it."""
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    recorder = EpisodeRecorder(1)
    ended: list = []
    while not ended:
        obs, reward, terminated, truncated, info = env.step(policy(base, obs))
        ended = recorder.step([reward], [terminated], [truncated],
                              single_env_infos(info, terminated or truncated))
    return dataclasses.replace(ended[0][1], seed=seed)
