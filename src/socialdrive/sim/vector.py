"""`make_vec`: N lane-change envs behind Gymnasium's VectorEnv API, on either backend.

* ``backend="batch"``: `socialdrive.sim.batch.vector_env.BatchVectorEnv` (numpy, fast).
* ``backend="highway"``: `HighwayVectorEnv`, a `SyncVectorEnv` of `LaneChangeEnv` (the reference).

Both autoreset in SAME_STEP mode, give the same info keys and dtypes (`info["action"]` is -1 after a
reset on both), and offer `interaction_state()`: float64 arrays (num_envs,) named av_x_prev, av_x,
tv_x_prev, tv_x, av_v, tv_v, av_a, tv_a (the x of the last two simulation frames, 0.1 s apart,
and the current speed and acceleration, as `LaneChangeEnv.frame_log()` records them).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

BACKENDS = ("batch", "highway")
INTERACTION_KEYS = ("av_x_prev", "av_x", "tv_x_prev", "tv_x", "av_v", "tv_v", "av_a", "tv_a")
NO_ACTION = -1


class _ResetActionInfo(gym.Wrapper):
    """info["action"] = -1 after a reset (LaneChangeEnv gives None), so that it is int64 throughout."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        info["action"] = NO_ACTION
        return obs, info


class HighwayVectorEnv(SyncVectorEnv):
    """`SyncVectorEnv` of `LaneChangeEnv`s (SAME_STEP autoreset) with `interaction_state()`."""

    def __init__(self, num_envs: int, config: Mapping[str, Any] | None = None,
                 seed: int | None = None) -> None:
        import socialdrive  # noqa: F401  (registers the env)
        from socialdrive.sim.env import ENV_ID

        config = dict(config or {})
        super().__init__([lambda: _ResetActionInfo(gym.make(ENV_ID, config=config))
                          for _ in range(num_envs)], autoreset_mode=AutoresetMode.SAME_STEP)
        self._first_seed = seed

    def reset(self, *, seed=None, options=None):
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        return super().reset(seed=seed, options=options)

    def interaction_state(self) -> dict[str, np.ndarray]:
        """From the last two rows of each env's per-frame trace (what `frame_log()` returns)."""
        from socialdrive.sim.env import ROLES, TRACE_FIELDS

        def col(role: str, field: str) -> int:  # trace rows: t, then TRACE_FIELDS per role
            return 1 + ROLES.index(role) * len(TRACE_FIELDS) + TRACE_FIELDS.index(field)

        out = {k: np.zeros(self.num_envs) for k in INTERACTION_KEYS}
        for i, env in enumerate(self.envs):
            trace = env.unwrapped.trace
            last, prev = trace[-1], trace[-2] if len(trace) > 1 else trace[-1]
            for role in ("av", "tv"):
                out[f"{role}_x_prev"][i] = prev[col(role, "x")]
                out[f"{role}_x"][i] = last[col(role, "x")]
                out[f"{role}_v"][i] = last[col(role, "speed")]
                out[f"{role}_a"][i] = last[col(role, "acc")]
        return out


def make_vec(num_envs: int, backend: str = "batch", config: Mapping[str, Any] | None = None,
             seed: int | None = None) -> gym.vector.VectorEnv:
    """`num_envs` lane-change envs on `backend`; `seed` seeds the first reset."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    if backend == "batch":
        from socialdrive.sim.batch.vector_env import BatchVectorEnv

        return BatchVectorEnv(int(num_envs), config, seed=seed)
    if backend == "highway":
        return HighwayVectorEnv(int(num_envs), config, seed=seed)
    raise ValueError(f"unknown backend {backend!r}; allowed: {list(BACKENDS)}")
