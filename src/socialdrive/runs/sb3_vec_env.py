"""`SB3VecEnv`: one of our Gymnasium vector envs (SAME_STEP autoreset) behind Stable-Baselines3's
`VecEnv` API, so that SB3's DQN trains on the same N envs as our agents.

SB3's conventions: observations flattened to (num_envs, features); on a done step the returned
observation is already the next episode's first one and `infos[i]["terminal_observation"]` holds
the last one (our `final_obs`); `infos[i]["TimeLimit.truncated"]` marks a time limit so that the
replay memory bootstraps there (as ours does); `infos[i]["episode"]` = {"r", "l", "t"} as SB3's
`Monitor` writes it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from socialdrive.sim.episode_stats import EpisodeRecorder


class SB3VecEnv(VecEnv):
    def __init__(self, env, seed: int | None = None) -> None:
        self.env = env
        n_features = int(np.prod(env.single_observation_space.shape))
        obs_space = spaces.Box(-np.inf, np.inf, (n_features,), np.float32)
        self.render_mode = None
        super().__init__(env.num_envs, obs_space, env.single_action_space)
        self._first_seed = seed
        self._actions: np.ndarray | None = None
        self._recorder = EpisodeRecorder(env.num_envs)
        self._t0 = time.perf_counter()
        self.returns: list[float] = []  # every finished episode's return, in order

    def _flat(self, obs) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32).reshape(self.num_envs, -1)

    def reset(self) -> np.ndarray:
        seed, self._first_seed = self._first_seed, None
        obs, _ = self.env.reset(seed=seed)
        self._recorder.reset()
        return self._flat(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.env.step(self._actions)
        rewards = np.asarray(rewards, dtype=np.float32)
        done = np.logical_or(terminated, truncated)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        # the float32 rewards SB3 sees are the ones summed (as SB3's Monitor sums what it returns)
        for i, o in self._recorder.step(rewards, terminated, truncated, info):
            infos[i]["terminal_observation"] = np.asarray(
                info["final_obs"][i], dtype=np.float32).reshape(-1)
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["episode"] = {"r": o.episode_return, "l": o.steps,
                                   "t": round(time.perf_counter() - self._t0, 3)}
            self.returns.append(o.episode_return)
        return self._flat(obs), rewards, done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name, None)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise NotImplementedError("SB3VecEnv has no per-env attributes to set")

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        raise NotImplementedError("SB3VecEnv forwards no per-env methods")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)
