"""`BatchVectorEnv`: the batch simulator behind Gymnasium's VectorEnv API (autoreset SAME_STEP).

Infos follow Gymnasium's vector convention (an array per key with a boolean mask `_key`; nested
dicts for `reward_terms`); an env that ends is reset in the same step, its last observation and
info under `final_obs` / `final_info`, as `SyncVectorEnv(..., autoreset_mode=SAME_STEP)` does.
`info["action"]` is the action taken, -1 after a reset (the highway-env vector env does the same).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from socialdrive.features.residual import lane_leader
from socialdrive.sim.batch.scenario import EnvStreams, scenarios_from_uniforms, uniform_columns
from socialdrive.sim.batch.simulator import BatchSimulator
from socialdrive.sim.belief import av_lane_leader
from socialdrive.sim.constants import AV, TV
from socialdrive.sim.noise import env_seeds

NO_ACTION = -1  # info["action"] after a reset


def vector_info(info: Mapping[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Per-env arrays as Gymnasium's vector infos: every key with its `_key` mask."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if isinstance(value, Mapping):
            out[key] = vector_info(value, mask)
        else:
            out[key] = value
        out[f"_{key}"] = mask.copy()
    return out


def _take(info: Mapping[str, Any], rows: np.ndarray, n: int) -> dict[str, Any]:
    """The values of `rows` only (the others zero / None), as SyncVectorEnv builds final_info."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if isinstance(value, Mapping):
            out[key] = _take(value, rows, n)
            continue
        shape = (n, *value.shape[1:])  # (n,) or, for a stream's tv_* arrays, (n, tv_count)
        arr = (np.zeros(shape, dtype=value.dtype) if value.dtype != object
               else np.full(shape, None, dtype=object))
        arr[rows] = value[rows]
        out[key] = arr
    return out


class BatchVectorEnv(VectorEnv):
    """N lane-change envs in numpy; `interaction_state()` for the intention features."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int, config: Mapping[str, Any] | None = None,
                 seed: int | None = None) -> None:
        self.sim = BatchSimulator(num_envs, config)
        self.num_envs = self.sim.n
        self.config = self.sim.config
        self.single_observation_space = spaces.Box(
            low=-np.inf, high=np.inf, shape=self.sim.observer.shape, dtype=np.float32)
        self.single_action_space = spaces.Discrete(5)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._first_seed = seed
        self._width = len(uniform_columns(self.config["tv_count"]))
        self._streams = EnvStreams(self.num_envs, seed, self._width)
        self.sim.noise.seed(seed)  # env i's observation noise from [seed + i, salt]
        self._actions = np.full(self.num_envs, NO_ACTION, dtype=np.int64)
        self.tv_count = int(self.config["tv_count"])
        #: the observations the last reset or step returned (None before the first reset)
        self.last_obs: np.ndarray | None = None

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """`seed`: an int s (env i's scenarios and noise from s + i, as Gymnasium's vector envs)
        or a list of one seed per env: N envs seeded [s, .., s + 7, t, .., t + 7] play exactly
        what two vector envs of 8 seeded s and t play."""
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        if seed is not None:
            seeds = env_seeds(seed, self.num_envs)  # ValueError on a wrong list
            self._streams = EnvStreams(self.num_envs, seeds, self._width)
            self.sim.noise.seed(seeds)
            self.action_space.seed(seeds[0])
        rows = np.arange(self.num_envs)
        if options and "scenarios" in options:
            scenarios = options["scenarios"]
        else:
            scenarios = self._sample(rows)
        self.sim.reset(rows, scenarios)
        self._actions[:] = NO_ACTION
        obs = self.last_obs = self.sim.observe()
        return obs, vector_info(self._info(), np.ones(self.num_envs, dtype=bool))

    def step(self, actions):
        self.sim.step(actions)  # checks them: ValueError naming shape, dtype or value
        self._actions = np.array(actions, dtype=np.int64)  # valid: the simulator took them
        obs = self.sim.observe()
        terms = self.sim.reward_terms()
        reward = np.asarray(self.sim.reward(terms), dtype=np.float64)
        terminated = self.sim.terminated()
        truncated = self.sim.truncated()
        info = self._info(terms)
        done = terminated | truncated
        all_envs = np.ones(self.num_envs, dtype=bool)
        if done.any():
            rows = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for r in rows:
                final_obs[r] = obs[r]
            final_info = vector_info(_take(info, rows, self.num_envs), done)
            self.sim.reset(rows, self._sample(rows))
            self._actions[rows] = NO_ACTION
            obs = obs.copy()
            obs[rows] = self.sim.observe(rows)
            info = self._info()
            out = vector_info(info, all_envs)
            out = {"final_obs": final_obs, "_final_obs": done.copy(),
                   "final_info": final_info, "_final_info": done.copy(), **out}
        else:
            out = vector_info(info, all_envs)
        self.last_obs = obs  # what a policy called with the env sees (`socialdrive voi --policy`)
        return obs, reward, terminated, truncated, out

    def _sample(self, rows: np.ndarray) -> dict[str, Any]:
        """Scenarios for `rows`, each from its own env's stream (see `EnvStreams`)."""
        return scenarios_from_uniforms(self.config, self._streams.draw(rows))

    def _info(self, terms=None) -> dict[str, Any]:
        info = self.sim.info(terms if terms is not None else self.sim.reward_terms())
        info["interaction"] = self.interaction_state()
        info["action"] = self._actions.copy()
        info["obs_rows"] = self.sim.obs_rows.copy()  # the vehicle each observation row shows
        return info

    def interaction_state(self) -> dict[str, np.ndarray]:
        """The AV's and TV's x at the last two frames, speed and acceleration, (num_envs,) each,
        and RES's inputs (`RES_STATE_KEYS`: the TV's lane leader, gap, leader speed, first-frame
        speed), then the belief filter's (`BELIEF_STATE_KEYS`: the AV's lateral position and
        speed, the lanes, the AV's own-lane leader).

        With a stream (`tv_count` k > 1) the tv_* entries are (num_envs, k): TV j in column j,
        in the stream order of the state arrays; the av_* entries stay (num_envs,)."""
        s = self.sim.state
        k = self.tv_count
        tv = TV if k == 1 else slice(TV, TV + k)
        # each TV's leader among all V vehicles (itself excluded: lane_leader takes d > 0 only),
        # one row per (env, TV); ties go to the first in the state order (AV, FV, TV 0, ...)
        n = self.num_envs
        has, gap, lead_v = lane_leader(s.x[:, TV:].reshape(-1), s.lane[:, TV:].reshape(-1),
                                       np.repeat(s.x, k, axis=0), np.repeat(s.v, k, axis=0),
                                       np.repeat(s.lane, k, axis=0))
        shape = (n,) if k == 1 else (n, k)
        # the AV's own-lane leader among the FV, the TVs and the lane end's obstacle (belief)
        av_has, av_gap, av_lead_v = av_lane_leader(s.x[:, AV], s.lane[:, AV], s.x[:, AV + 1:],
                                                   s.v[:, AV + 1:], s.lane[:, AV + 1:],
                                                   self.sim.lane_end)
        return {
            "av_x_prev": s.x_prev[:, AV].copy(), "av_x": s.x[:, AV].copy(),
            "tv_x_prev": s.x_prev[:, tv].copy(), "tv_x": s.x[:, tv].copy(),
            "av_v": s.v[:, AV].copy(), "tv_v": s.v[:, tv].copy(),
            "av_a": s.acc[:, AV].copy(), "tv_a": s.acc[:, tv].copy(),
            "tv_has_leader": has.astype(np.float64).reshape(shape),
            "tv_leader_gap": gap.reshape(shape), "tv_leader_v": lead_v.reshape(shape),
            "tv_v0": s.v_start[:, tv].copy(),
            "av_y": s.y[:, AV].copy(), "av_vy": s.v[:, AV] * s.sin_h[:, AV],
            "av_lane": s.lane[:, AV].astype(np.float64),
            "tv_lane": s.lane[:, tv].astype(np.float64),
            "av_has_leader": av_has.astype(np.float64), "av_leader_gap": av_gap,
            "av_leader_v": av_lead_v,
        }


def vector_entry_point(num_envs: int = 1, config: Mapping[str, Any] | None = None,
                       seed: int | None = None, **kwargs: Any) -> BatchVectorEnv:
    """`gym.make_vec("socialdrive/LaneChange-v0", num_envs=N, config=...)`'s vector env: the
    batch backend (its `vector_entry_point`). Keyword arguments beyond `config` and `seed` are
    refused, naming them (`render_mode`: the batch backend does not draw; use
    ``vectorization_mode="sync"`` for N highway-env envs)."""
    kwargs.pop("max_episode_steps", None)  # Gymnasium passes the spec's (None here)
    if kwargs:
        raise ValueError(f"gym.make_vec(socialdrive/LaneChange-v0): the batch backend takes "
                         f"num_envs, config and seed, not {sorted(kwargs)}; "
                         f"vectorization_mode='sync' makes highway-env envs")
    return BatchVectorEnv(num_envs, config, seed=seed)
