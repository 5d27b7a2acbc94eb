"""Whole episodes on the batch backend: one `EpisodeOutcome` per env, as `sim.episodes.run_episode`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.batch.simulator import BatchSimulator
from socialdrive.sim.episodes import EpisodeOutcome


def run_batch_episodes(policy: str, episodes: int, config: Mapping[str, Any] | None = None,
                       seed: int = 0) -> list[EpisodeOutcome]:
    """`episodes` episodes in lockstep, scenarios drawn from `seed`, the vectorised `policy`
    (a random policy from the independent stream [seed, 1])."""
    sim = BatchSimulator(episodes, config)
    rng = np.random.default_rng(seed)
    sim.reset(np.arange(episodes), sample_scenarios(sim.config, rng, episodes))
    act = make_batch_policy(policy, seed=np.random.SeedSequence([seed, 1]))
    n = episodes
    live = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    total = np.zeros(n)
    speed_sum = np.zeros(n)
    merged_ahead = np.zeros(n, dtype=bool)
    completed = np.zeros(n, dtype=bool)
    truncated = np.zeros(n, dtype=bool)
    final: dict[str, np.ndarray] = {}
    while live.any():
        sim.step(act(sim))
        terms = sim.reward_terms()
        reward = sim.reward(terms)
        term, trunc = sim.terminated(), sim.truncated()
        info = sim.info(terms)
        total += np.where(live, reward, 0.0)
        speed_sum += np.where(live, info["speed"], 0.0)
        steps += live
        first = live & info["lane_change_completed"] & ~completed
        merged_ahead |= first & ~info["tv_ahead"]
        completed |= first
        ended = live & (term | trunc)
        truncated |= ended & trunc
        for key in ("crashed", "lane_change_completed", "success", "tv_ahead",
                    "reached_destination"):
            final.setdefault(key, np.zeros(n, dtype=bool))
            final[key] = np.where(ended, info[key], final[key])
        live &= ~ended
    return [EpisodeOutcome(
        seed=None, tv_intention=str(sim.intention[i]), crashed=bool(final["crashed"][i]),
        lane_change_completed=bool(final["lane_change_completed"][i]),
        success=bool(final["success"][i]), merged_ahead_of_tv=bool(merged_ahead[i]),
        tv_ahead_at_end=bool(final["tv_ahead"][i]),
        reached_destination=bool(final["reached_destination"][i]), truncated=bool(truncated[i]),
        steps=int(steps[i]), episode_return=float(total[i]), avg_speed=float(speed_sum[i] / steps[i]),
    ) for i in range(n)]
