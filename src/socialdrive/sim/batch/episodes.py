"""Whole episodes on the batch backend: one `EpisodeOutcome` per env, as `sim.episodes.run_episode`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.recorder import EpisodeOutcome, RecordEpisodes


def run_batch_episodes(policy: str | Callable, episodes: int,
                       config: Mapping[str, Any] | None = None,
                       seed: int = 0) -> list[EpisodeOutcome]:
    """`episodes` episodes in lockstep, one per env, scenarios drawn from `seed`, the vectorised
    `policy` (a random policy from the independent stream [seed, 1]), or a callable
    `policy(batch_vector_env) -> actions (N,)`; each env's first episode as the episode recorder
    counts it (the autoreset's next episodes are not counted)."""
    env = RecordEpisodes(BatchVectorEnv(episodes, config))
    sim = env.unwrapped.sim
    env.reset(options={"scenarios": sample_scenarios(sim.config, np.random.default_rng(seed),
                                                     episodes)})
    if callable(policy):
        venv = env.unwrapped
        act = lambda _sim: policy(venv)  # noqa: E731
    else:
        act = make_batch_policy(policy, seed=np.random.SeedSequence([seed, 1]))
    outcomes: list[EpisodeOutcome | None] = [None] * episodes
    left = episodes
    while left:
        env.step(act(sim))
        for i, outcome in env.finished:
            if outcomes[i] is None:
                outcomes[i] = outcome
                left -= 1
    return outcomes  # type: ignore[return-value]
