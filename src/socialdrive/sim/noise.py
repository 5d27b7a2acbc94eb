"""Observation noise: what the AV's sensors get wrong, written once over the arrays of N envs.

Config keys ``obs_noise_position`` (m) and ``obs_noise_speed`` (m/s), the standard deviations of
zero-mean Gaussian noise on the *observed* x, y and vx, vy of every vehicle other than the AV
(the AV knows itself).  The noise is added to the kinematics arrays just before the Kinematics
observation (:class:`socialdrive.sim.observation.KinematicsObserver`) is computed, so the
observation's perception (who is within range, the order) sees the noisy positions too; the
dynamics, the TV model and the scripted policies read the true state.  Both backends call
:meth:`ObservationNoise.apply`: the batch simulator with its state arrays, highway-env's
``FastKinematicObservation`` with its vehicles as arrays of shape (1, V).

**Randomness.**  One generator per env, never one that draws scenarios: env i's is
``default_rng([seed_i, OBS_NOISE_SALT])`` where ``seed_i`` is the seed its scenario stream was
given (highway-env: the episode's ``reset(seed=...)``; batch: ``EnvStreams``' ``seed + i``), and
fresh entropy without a seed.  Like the scenario streams it then runs on across the episodes
that follow without a seed.  Each observation of env i draws ``standard_normal((4, V - 1))``
from its generator: rows x, y, vx, vy; columns the other vehicles in array order.  The four rows
are drawn whichever key is on, so the position noise of a seed is the same with or without
speed noise.  With both keys 0 nothing is drawn and the arrays pass through untouched.

**Speeds.**  The observer takes speed and heading and computes vx = v cos h, vy = v sin h.  The
noisy vx', vy' are returned as v' = hypot(vx', vy'), cos h' = vx'/v', sin h' = vy'/v' (cos 1,
sin 0 when v' = 0), so the observer's products give vx', vy' back (to rounding).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from socialdrive.sim.constants import AV

#: Mixed into every noise generator's seed: never the stream of the scenario draws.
OBS_NOISE_SALT = 0x0B5
NOISE_KEYS = ("obs_noise_position", "obs_noise_speed")


def env_seeds(seed: int | Sequence[int] | None, n: int) -> list[int | None]:
    """The seed of each of `n` envs, as Gymnasium's vector envs take `reset(seed=...)`: an int s
    seeds env i with s + i, a sequence of n ints env i with seed[i], None leaves each to fresh
    entropy. ValueError when a sequence does not hold n ints."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n or not all(isinstance(s, int | np.integer) and not isinstance(s, bool)
                                  for s in seeds):
        raise ValueError(f"seed: give an int or a list of {n} ints (one per env), got {seed!r}")
    return [int(s) for s in seeds]


def noise_generator(seed: int | None) -> np.random.Generator:
    """The noise generator of an env whose scenario stream has ``seed`` (None: fresh entropy)."""
    return np.random.default_rng(None if seed is None else [int(seed), OBS_NOISE_SALT])


class ObservationNoise:
    """The noise of ``n`` envs' observations (see the module docstring)."""

    def __init__(self, position_std: float = 0.0, speed_std: float = 0.0, n: int = 1) -> None:
        self.position_std = float(position_std)
        self.speed_std = float(speed_std)
        self.rngs: list[np.random.Generator | None] = [None] * int(n)
        self._generator_seen: Any = None

    @classmethod
    def from_config(cls, config: Mapping[str, Any], n: int = 1) -> ObservationNoise:
        return cls(config.get("obs_noise_position", 0.0) or 0.0,
                   config.get("obs_noise_speed", 0.0) or 0.0, n)

    @property
    def active(self) -> bool:
        return self.position_std > 0 or self.speed_std > 0

    def seed(self, seed: int | Sequence[int] | None) -> None:
        """Env i's generator from ``seed + i``, or from ``seed[i]`` given one seed per env
        (`env_seeds`; None: fresh entropy); nothing when inactive."""
        if self.active:
            self.rngs = [noise_generator(s) for s in env_seeds(seed, len(self.rngs))]

    def follow_episode_seed(self, env: Any) -> None:
        """A gymnasium env of one episode at a time: reseed from the env's seed whenever its
        ``np_random`` is a new generator (``reset(seed=s)`` makes one; ``reset()`` keeps it).
        A generator set directly (seed -1) gives fresh entropy."""
        generator = env.np_random  # initialises the env's generator and seed together
        if generator is not self._generator_seen:
            self._generator_seen = generator
            seed = env.np_random_seed
            self.seed(None if seed is None or seed < 0 else int(seed))

    def apply(self, x: np.ndarray, y: np.ndarray, cos_h: np.ndarray, sin_h: np.ndarray,
              v: np.ndarray, rows: np.ndarray | None = None, episode_of: Any = None
              ) -> tuple[np.ndarray, ...]:
        """The observed (x, y, cos_h, sin_h, v) of arrays (N, V) whose row k is env
        ``rows[k]`` (default: env k); the inputs themselves when inactive.  ``episode_of``:
        a gymnasium env to :meth:`follow_episode_seed` first (highway-env)."""
        if not self.active:
            return x, y, cos_h, sin_h, v
        if episode_of is not None:
            self.follow_episode_seed(episode_of)
        n, m = x.shape
        rows = np.arange(n) if rows is None else np.asarray(rows, dtype=np.int64)
        z = np.stack([self._rng(int(r)).standard_normal((4, m - 1)) for r in rows])
        others = np.flatnonzero(np.arange(m) != AV)
        x, y = x.copy(), y.copy()
        vx, vy = v * cos_h, v * sin_h
        x[:, others] += self.position_std * z[:, 0]
        y[:, others] += self.position_std * z[:, 1]
        vx[:, others] += self.speed_std * z[:, 2]
        vy[:, others] += self.speed_std * z[:, 3]
        speed = np.hypot(vx, vy)
        moving = speed > 0
        cos_o = np.where(moving, vx / np.where(moving, speed, 1.0), 1.0)
        sin_o = np.where(moving, vy / np.where(moving, speed, 1.0), 0.0)
        cos_o[:, AV], sin_o[:, AV], speed[:, AV] = cos_h[:, AV], sin_h[:, AV], v[:, AV]
        return x, y, cos_o, sin_o, speed

    def _rng(self, row: int) -> np.random.Generator:
        rng = self.rngs[row]
        if rng is None:  # never seeded: fresh entropy
            rng = self.rngs[row] = noise_generator(None)
        return rng
