"""One batch-backend episode at a time behind `gymnasium.Env`, for libraries that want a plain
env (Stable-Baselines3): the vector env's autoreset is held back until `reset()`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from socialdrive.sim.actions import check_action
from socialdrive.sim.batch.vector_env import BatchVectorEnv


def unbatch_info(info: Mapping[str, Any], i: int = 0) -> dict[str, Any]:
    """Env `i`'s entries of a vector info (masks `_key` dropped; nested dicts kept nested)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        out[key] = unbatch_info(value, i) if isinstance(value, Mapping) else value[i].item() \
            if isinstance(value[i], np.generic) else value[i]
    return out


class BatchSingleEnv(gym.Env):
    """A `gymnasium.Env` over a `BatchVectorEnv` of one env; `reset(seed=s)` reseeds its stream."""

    metadata = {"render_modes": []}

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        self.venv = BatchVectorEnv(1, config)
        self.observation_space = self.venv.single_observation_space
        self.action_space = self.venv.single_action_space
        self._pending: tuple[np.ndarray, dict[str, Any]] | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None or options is not None or self._pending is None:
            obs, info = self.venv.reset(seed=seed, options=options)
        else:
            obs, info = self._pending  # the episode the vector env already started
        self._pending = None
        return obs[0], unbatch_info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.venv.step(np.array([check_action(action)]))
        if terminated[0] or truncated[0]:
            self._pending = (obs, info)
            return (info["final_obs"][0], float(reward[0]), bool(terminated[0]),
                    bool(truncated[0]), unbatch_info(info["final_info"]))
        return obs[0], float(reward[0]), False, False, unbatch_info(info)
