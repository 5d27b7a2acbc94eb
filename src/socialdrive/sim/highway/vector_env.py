"""`HighwayVectorEnv`: highway-env's `LaneChangeEnv` behind Gymnasium's VectorEnv API (autoreset
SAME_STEP), the highway backend of `socialdrive.sim.vector.make_vec` (the batch backend's is
`socialdrive.sim.batch.vector_env.BatchVectorEnv`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from socialdrive.sim.actions import check_actions
from socialdrive.sim.constants import INTERACTION_KEYS


class HighwayVectorEnv(SyncVectorEnv):
    """`SyncVectorEnv` of `LaneChangeEnv`s (SAME_STEP autoreset) with `interaction_state()`."""

    def __init__(self, num_envs: int, config: Mapping[str, Any] | None = None,
                 seed: int | None = None, render_mode: str | None = None) -> None:
        from socialdrive.sim.constants import ENV_ID

        config = dict(config or {})
        super().__init__([lambda: gym.make(ENV_ID, config=config, render_mode=render_mode)
                          for _ in range(num_envs)], autoreset_mode=AutoresetMode.SAME_STEP)
        self._first_seed = seed
        self.tv_count = int(self.envs[0].unwrapped.config["tv_count"])

    def reset(self, *, seed=None, options=None):
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        return super().reset(seed=seed, options=options)

    def step(self, actions):
        # checked before any env steps (SyncVectorEnv's zip would step some envs, then fail)
        return super().step(check_actions(actions, self.num_envs))

    def interaction_state(self) -> dict[str, np.ndarray]:
        """Each env's `LaneChangeEnv.interaction_state()` (its last two trace rows), stacked:
        (num_envs,) arrays, and for a stream (`tv_count` k > 1) the tv_* ones (num_envs, k)."""
        states = [env.unwrapped.interaction_state() for env in self.envs]  # stream: tv_* (k,)
        return {k: np.array([st[k] for st in states], dtype=np.float64) for k in INTERACTION_KEYS}
