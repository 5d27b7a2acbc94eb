"""Run whole episodes of the lane-change environment under a policy and summarise them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class EpisodeOutcome:
    """What happened in one episode."""

    seed: int | None
    tv_intention: str
    crashed: bool
    lane_change_completed: bool
    success: bool
    merged_ahead_of_tv: bool  # at the lane change, the TV was behind the AV (the TV yielded)
    tv_ahead_at_end: bool
    reached_destination: bool
    truncated: bool
    steps: int
    episode_return: float
    avg_speed: float

    @property
    def outcome(self) -> str:
        """collision, success or neither: the three outcomes add up to 100 %."""
        if self.crashed:
            return "collision"
        return "success" if self.success else "neither"

    def as_dict(self) -> dict:
        return {**asdict(self), "outcome": self.outcome}


def run_episode(env, policy: Callable, seed: int | None = None) -> EpisodeOutcome:
    """Play one episode of `env` (a Gymnasium env, wrapped or not) with `policy(unwrapped, obs)`."""
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    total, speeds, steps = 0.0, [], 0
    merged_ahead = False
    completed_before = False
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(base, obs))
        total += float(reward)
        speeds.append(info["speed"])
        steps += 1
        if info["lane_change_completed"] and not completed_before:
            merged_ahead = not info["tv_ahead"]
            completed_before = True
    return EpisodeOutcome(
        seed=seed,
        tv_intention=info["tv_intention"],
        crashed=info["crashed"],
        lane_change_completed=info["lane_change_completed"],
        success=info["success"],
        merged_ahead_of_tv=merged_ahead,
        tv_ahead_at_end=info["tv_ahead"],
        reached_destination=info["reached_destination"],
        truncated=bool(truncated),
        steps=steps,
        episode_return=total,
        avg_speed=float(np.mean(speeds)) if speeds else float(base.vehicle.speed),
    )
