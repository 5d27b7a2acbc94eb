"""Whole episodes on the batch backend: one `EpisodeOutcome` per env, as `sim.episodes.run_episode`.

`run_batch_episodes` runs all the episodes in lockstep at once; `iter_batch_episodes` runs them
in chunks of at most `CHUNK` envs, so that its memory is one chunk's whatever the episode count.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.episode_stats import EpisodeOutcome, RecordEpisodes

#: envs in lockstep at a time in `iter_batch_episodes` (a chunk's state, a few MB per
#: thousand envs, is all it holds)
CHUNK = 10_000


def run_batch_episodes(policy: str | Callable, episodes: int,
                       config: Mapping[str, Any] | None = None,
                       seed: int = 0) -> list[EpisodeOutcome]:
    """`episodes` episodes in lockstep, one per env, scenarios drawn from `seed`, the vectorised
    `policy` (a random policy from the independent stream [seed, 1]), or a callable
    `policy(batch_vector_env) -> actions (N,)`; each env's first episode as the episode recorder
    counts it (the autoreset's next episodes are not counted)."""
    return [o for part in iter_batch_episodes(policy, episodes, config, seed, chunk=episodes)
            for o in part]


def iter_batch_episodes(policy: str | Callable, episodes: int,
                        config: Mapping[str, Any] | None = None, seed: int = 0,
                        chunk: int | None = None) -> Iterator[list[EpisodeOutcome]]:
    """`run_batch_episodes`'s outcomes in episode order, a list per chunk of at most `chunk`
    (None: `CHUNK`) episodes run in lockstep (memory: one chunk's, whatever `episodes`).

    Episode i's scenario is row i of the uniforms drawn from `default_rng(seed)` for any
    `chunk` (the rows are drawn one chunk after the other from the same stream), and the
    scripted policies act env by env, so a scripted policy's outcomes do not depend on
    `chunk`; the random policy's do (its actions are drawn step by step over a chunk's envs),
    and a callable is called with each chunk's vector env."""
    chunk = CHUNK if chunk is None else chunk
    check_bounds({"episodes": episodes, "chunk": chunk},
                 {"episodes": POSITIVE_INTEGER, "chunk": POSITIVE_INTEGER})
    rng = np.random.default_rng(seed)
    kernel = None if callable(policy) else make_batch_policy(
        policy, seed=np.random.SeedSequence([seed, 1]))
    for start in range(0, episodes, chunk):
        n = min(chunk, episodes - start)
        env = RecordEpisodes(BatchVectorEnv(n, config))
        sim = env.unwrapped.sim
        env.reset(options={"scenarios": sample_scenarios(sim.config, rng, n)})
        if kernel is None:
            venv = env.unwrapped
            act = lambda _sim, venv=venv: policy(venv)  # noqa: E731
        else:
            act = kernel
        yield _first_episodes(env, sim, act, n)


class EpisodeList(list):
    """A list of `EpisodeOutcome`, one per env in env order, with `tv_brake_max` and
    `tv_brake_loss` (float (n,)): each episode's `BatchSimulator.tv_brake_max` (m/s^2) and
    `tv_brake_loss` (m/s), the courtesy measures of `socialdrive voi`, which the episode
    recorder shared with highway-env does not keep."""

    tv_brake_max: np.ndarray
    tv_brake_loss: np.ndarray


def _first_episodes(env: RecordEpisodes, sim, act: Callable, n: int) -> EpisodeList:
    """Step the `n` envs until each has ended its first episode; those episodes, in env order."""
    outcomes: list[EpisodeOutcome | None] = [None] * n
    brakes, losses = np.zeros(n), np.zeros(n)
    left = n
    while left:
        env.step(act(sim))
        for i, outcome in env.finished:
            if outcomes[i] is None:
                outcomes[i] = outcome
                brakes[i] = sim.ended_tv_brake_max[i]  # the vector env has reset env i already
                losses[i] = sim.ended_tv_brake_loss[i]
                left -= 1
    out = EpisodeList(outcomes)
    out.tv_brake_max, out.tv_brake_loss = brakes, losses
    return out
