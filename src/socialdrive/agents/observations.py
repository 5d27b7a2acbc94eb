"""What each method sees: vector-env wrappers that extend the Kinematics observation.

* `IntentionObservation` (DQN-YI): the flat Kinematics observation plus P(yield) of the TV (of
  each TV of a stream of `tv_count` k, pair by pair: k numbers),
  computed online at every step, for every environment of the batch in one call, from the AV's
  and TV's last two simulation frames (`info["interaction"]`) with the feature function and the
  numpy posterior of `socialdrive.intent` (the very functions the NGSIM evaluation uses).
  The evidence is the model's features (`model.features`), each computed online by its
  registered ``step`` function (`socialdrive.features.evidence`; e.g. RES for a paper+res
  model, DQN-YI+RES).
* `BeliefObservation` (DQN-YI-belief): the flat Kinematics observation plus the belief
  filter's P(yield) of each TV (`socialdrive.sim.belief`: the log-odds of yielding from the TV's
  observed accelerations under the svo driver model's two classes), at the same columns as
  DQN-YI's; the filter of an env starts again at the prior when its episode resets.
* `OracleObservation` (ablation, the upper bound): plus the TV's true intention (1 = yielding;
  a stream: each TV's, k numbers).
* `aligned=True` (both): the intention inputs follow the Kinematics rows instead of the TVs'
  stream order: for each row, a flag (the row shows a TV) and that TV's P(yield) or true
  intention (0 on the AV's, the FV's, the lane end's and empty rows), from `info["obs_rows"]`
  (the vehicle each row shows, which both backends report with the observation). A stream's TV j is then wherever
  the distance order puts it, as the Kinematics row it belongs to.
* `HistoryObservation` (ablation): the last `k` Kinematics observations, newest first, zeros
  before the episode's first step: does the Bayesian network add anything beyond history?
* `FlatObservation` (the baselines): the same Kinematics observation, flattened.

All expect Gymnasium's SAME_STEP autoreset: where an episode ended, `infos["final_obs"]` and
`infos["final_info"]` hold its last observation and info, and the returned observation and
`infos` already belong to the next episode. The wrappers rewrite `final_obs` the same way, so
a learner bootstraps a truncated episode from the observation it would have seen.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper

from socialdrive.agents.estimators import (
    BeliefEstimator,
    NetworkEstimator,
    _is_estimator,
    checked,
    peek,
)
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.features.evidence import state_keys_of, step_values
from socialdrive.intent.model import IntentModel
from socialdrive.intent.posterior import posterior_yield
from socialdrive.sim.belief import BeliefSettings
from socialdrive.sim.constants import INTERACTION_KEYS, INTERACTION_STATE_KEYS, TV


def _require_same_step(env: VectorEnv) -> None:
    mode = env.metadata.get("autoreset_mode")
    if mode not in (AutoresetMode.SAME_STEP, "same-step", "SAME_STEP"):
        raise ValueError(f"observation wrappers need autoreset mode SAME_STEP, the env has {mode!r}")


def state_keys(model: IntentModel) -> tuple[str, ...]:
    """The interaction-state keys `model`'s evidence reads (its features' ``state_keys``), in
    the order of `INTERACTION_STATE_KEYS` (a key the simulator does not have comes last):
    `INTERACTION_KEYS` for the paper's four features, and `RES_STATE_KEYS` too with RES."""
    keys = state_keys_of(model.features)
    return (*(k for k in INTERACTION_STATE_KEYS if k in keys),
            *(k for k in keys if k not in INTERACTION_STATE_KEYS))


def interaction_arrays(inter: Mapping[str, Any], n: int, tv_count: int = 1,
                       where: str = "interaction",
                       keys: tuple[str, ...] = INTERACTION_KEYS) -> dict[str, np.ndarray]:
    """The `keys` (by default `INTERACTION_KEYS`; `state_keys(model)` for a model's) of an
    interaction state as float64 arrays: av_* (n,), tv_* (n,) for one TV and (n, tv_count)
    for a stream (TV j in column j).  ValueError naming the key when one is missing or of
    another size."""
    missing = [k for k in keys if k not in inter]
    if missing:
        raise ValueError(f"{where}: info['interaction'] lacks {missing}")
    out = {}
    for key in keys:
        shape = (n, tv_count) if tv_count > 1 and key.startswith("tv_") else (n,)
        arr = np.asarray(inter[key], dtype=np.float64)
        if arr.size != int(np.prod(shape)):
            raise ValueError(f"{where}: info['interaction'][{key!r}] has shape {arr.shape}, "
                             f"expected {shape} (tv_count={tv_count})")
        out[key] = arr.reshape(shape)
    return out


def _interaction(info: dict[str, Any], n: int, where: str, tv_count: int = 1,
                 keys: tuple[str, ...] = INTERACTION_KEYS) -> dict[str, np.ndarray]:
    inter = info.get("interaction")
    if not isinstance(inter, dict):
        raise ValueError(f"{where}: the env's info has no 'interaction' entry")
    return interaction_arrays(inter, n, tv_count, where, keys)


def online_evidence(names: tuple[str, ...], state: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The features `names` of a batch of interaction states, each by its registered ``step``
    function: (N,) for one TV; for a stream (tv_* entries (N, k), av_* (N,)) pair by pair,
    (N, k): column j is the AV's and TV j's (the av_* entries broadcast against every TV's
    column).  ValueError naming a missing key and the feature that needs it."""
    # a missing key is left out here: `step_values` then names it and the feature that needs it
    arrays = {k: np.asarray(state[k], dtype=np.float64) for k in state_keys_of(names)
              if k in state}
    ndim = max((v.ndim for k, v in arrays.items() if k.startswith("tv_")), default=0)
    if ndim == 2:  # a stream: the AV's (N,) against every TV's column (not along the last axis)
        arrays = {k: v.reshape(v.shape + (1,) * (ndim - v.ndim)) if k.startswith("av_") else v
                  for k, v in arrays.items()}
    return step_values(names, arrays)


def online_feature(state: Mapping[str, Any], name: str) -> np.ndarray:
    """One feature `name` (e.g. RES) of each TV from an interaction state (`online_evidence`)."""
    return online_evidence((name,), state)[name]


def yield_probability(model: IntentModel, state: Mapping[str, np.ndarray]) -> np.ndarray:
    """P(yield) of the TV for a batch of interaction states (keys `state_keys(model)`): (N,)
    for one TV; for a stream pair by pair, (N, k): column j is the network applied to the AV
    and TV j.  The evidence is `online_evidence` of the model's features (the paper's four,
    and RES for a paper+res model)."""
    return posterior_yield(model, online_evidence(model.features, state))


def env_tv_count(env: VectorEnv, tv_count: int | None = None) -> int:
    """The number of TVs of `env` (its `tv_count`, which both backends' vector envs expose), or
    `tv_count` when given (it must then agree with the env's)."""
    own = getattr(env.unwrapped, "tv_count", None)
    if tv_count is not None:
        check_bounds({"tv_count": tv_count}, {"tv_count": POSITIVE_INTEGER},
                     what="observation wrapper:")
        if own is not None and int(own) != tv_count:
            raise ValueError(f"tv_count={tv_count} but the env has tv_count={own}")
        return int(tv_count)
    if own is None:
        raise ValueError(f"{type(env.unwrapped).__name__} does not say its tv_count; pass "
                         "tv_count= to the observation wrapper")
    return int(own)


def observed_rows(info: dict[str, Any], n: int, count: int, where: str,
                  rows: np.ndarray | None = None) -> np.ndarray:
    """(n, count) int64: the vehicle each Kinematics row shows (`info["obs_rows"]`: 0 the AV, 1
    the FV, 2 + j TV j, -2 the lane end's obstacle, -1 an empty row); envs outside `rows` (e.g.
    final_info's envs that did not end) are -1."""
    if "obs_rows" not in info:
        raise ValueError(f"{where}: the env's info has no 'obs_rows' (the vehicle each "
                         "observation row shows): aligned intention inputs need the "
                         "FastKinematics observation (the default) on either backend")
    shown = np.asarray(info["obs_rows"], dtype=np.int64).reshape(n, count)
    return shown if rows is None else np.where(np.asarray(rows)[:, None], shown, -1)


def align_to_rows(values: np.ndarray, shown: np.ndarray) -> np.ndarray:
    """(n, 2 * count) float32: for each Kinematics row r, [1 if it shows a TV else 0, that TV's
    value of `values` (n, k) (0 for the AV, the FV, the lane end's obstacle and empty rows)]."""
    n, k = values.shape
    tv = shown - TV
    is_tv = (tv >= 0) & (tv < k)
    value = np.take_along_axis(values, np.clip(tv, 0, k - 1), axis=1)
    pairs = np.stack([is_tv.astype(np.float64), np.where(is_tv, value, 0.0)], axis=2)
    return pairs.reshape(n, -1).astype(np.float32)


def values_of_rows(pairs: np.ndarray, shown: np.ndarray, k: int) -> np.ndarray:
    """`align_to_rows`' inverse: (n, k) the value each of the k TVs has in `pairs` (n, 2 *
    count), nan for a TV that no Kinematics row shows (`shown` (n, count): the vehicle of each
    row, `info["obs_rows"]`)."""
    n, count = shown.shape
    pairs = np.asarray(pairs, dtype=np.float64).reshape(n, count, 2)
    out = np.full((n, k), np.nan)
    for r in range(count):
        tv = shown[:, r] - TV
        hit = (tv >= 0) & (tv < k) & (pairs[:, r, 0] > 0.5)
        out[hit, tv[hit]] = pairs[hit, r, 1]
    return out


class _ExtendedObservation(VectorWrapper):
    """Base: a flat observation of `extra_dim` more numbers than the Kinematics matrix."""

    extra_dim = 0
    low, high = -np.inf, np.inf

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env)
        _require_same_step(env)
        base = env.single_observation_space
        self.base_dim = int(np.prod(base.shape))
        dim = self.flat_dim()
        self.single_observation_space = gym.spaces.Box(self.low, self.high, (dim,), np.float32)
        self.observation_space = gym.spaces.Box(self.low, self.high, (self.num_envs, dim),
                                                np.float32)

    def flat_dim(self) -> int:
        return self.base_dim + self.extra_dim

    # subclasses: the new observation of every env, and of the envs whose episode just ended
    def _current(self, obs: np.ndarray, infos: dict[str, Any]) -> np.ndarray:
        raise NotImplementedError

    def _final(self, final_obs: np.ndarray, final_info: dict[str, Any],
               done: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _flat(self, obs) -> np.ndarray:
        return np.asarray(obs, dtype=np.float32).reshape(self.num_envs, self.base_dim)

    def reset(self, *, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self._on_reset(np.ones(self.num_envs, dtype=bool))
        return self._current(self._flat(obs), infos), infos

    def _on_reset(self, done: np.ndarray) -> None:
        """Forget per-episode memory of the envs in `done`."""

    def step(self, actions):
        obs, rewards, terminated, truncated, infos = self.env.step(actions)
        done = np.logical_or(terminated, truncated)
        if done.any():
            final = np.zeros((self.num_envs, self.base_dim), dtype=np.float32)
            for i in np.flatnonzero(done):
                final[i] = np.asarray(infos["final_obs"][i], dtype=np.float32).reshape(-1)
            new_final = self._final(final, infos["final_info"], done)
            infos = dict(infos)
            final_obs = np.empty(self.num_envs, dtype=object)
            for i in range(self.num_envs):
                final_obs[i] = new_final[i] if done[i] else None
            infos["final_obs"] = final_obs
            self._on_reset(done)
        return self._current(self._flat(obs), infos), rewards, terminated, truncated, infos


class FlatObservation(_ExtendedObservation):
    """The Kinematics observation, flattened: what the baselines see."""

    def _current(self, obs, infos):
        return obs

    def _final(self, final_obs, final_info, done):
        return final_obs


class _PerTVObservation(_ExtendedObservation):
    """Base of the observations that add a value per TV: in the TVs' stream order (TV j's at
    column base_dim + j), or with `aligned` a (flag, value) pair per Kinematics row
    (`align_to_rows`)."""

    def __init__(self, env: VectorEnv, tv_count: int | None = None, aligned: bool = False
                 ) -> None:
        self.tv_count = env_tv_count(env, tv_count)
        self.aligned = aligned
        self.rows_count = int(env.single_observation_space.shape[0])
        self.extra_dim = 2 * self.rows_count if aligned else self.tv_count
        super().__init__(env)

    def _extra(self, values: np.ndarray, info: dict[str, Any], where: str,
               rows: np.ndarray | None = None) -> np.ndarray:
        """`values` (N, k) as this observation's extra columns."""
        if not self.aligned:
            return values
        return align_to_rows(values, observed_rows(info, self.num_envs, self.rows_count, where,
                                                   rows))


class EstimateObservation(_PerTVObservation):
    """DQN-YI's state with any intention estimator (`agents.estimators`): the flat Kinematics
    observation and the estimator's P(yield) of each TV, TV j's at column base_dim + j; with
    `aligned`, a (flag, P(yield)) pair per Kinematics row (`align_to_rows`). The estimator is
    reset for these envs and the scenario (`config`, by default the env's), asked once per step
    with `info["interaction"]`'s keys it reads (the envs whose episode has just begun marked
    fresh), and an ended episode's `final_obs` carries its `peek` (the estimate after the last
    step, the next episode's state kept)."""

    def __init__(self, env: VectorEnv, estimator: Any, tv_count: int | None = None,
                 aligned: bool = False, config: Mapping[str, Any] | None = None) -> None:
        if not _is_estimator(estimator):
            raise ValueError(f"{type(self).__name__} needs an estimator (keys, reset, "
                             f"estimate: socialdrive.agents.estimators), got "
                             f"{type(estimator).__name__}")
        super().__init__(env, tv_count, aligned)
        self.estimator = estimator
        self.keys = tuple(estimator.keys)
        estimator.reset(self.num_envs, self.tv_count, env_config(env) if config is None else config)
        self._fresh = np.ones(self.num_envs, dtype=bool)
        self.where = type(self).__name__

    def _on_reset(self, done: np.ndarray) -> None:
        self._fresh |= done

    def _state(self, info: dict[str, Any], where: str) -> dict[str, np.ndarray]:
        return _interaction(info, self.num_envs, where, self.tv_count, self.keys)

    def _current(self, obs, infos):
        state = self._state(infos, self.where)
        p = checked(self.estimator.estimate(state, self._fresh.copy()),
                    (self.num_envs, self.tv_count), self.estimator)
        self._fresh[:] = False
        return np.concatenate([obs, self._extra(p, infos, self.where).astype(np.float32)],
                              axis=1)

    def _final(self, final_obs, final_info, done):
        where = f"{self.where} (final_info)"
        with np.errstate(all="ignore"):  # the envs that did not end hold zeros there
            p = np.asarray(peek(self.estimator, self._state(final_info, where), self.num_envs),
                           dtype=np.float64).reshape(self.num_envs, self.tv_count)
        p = np.where(done[:, None], p, 0.0)
        checked(p[done], (int(done.sum()), self.tv_count), self.estimator)
        p = self._extra(p, final_info, where, rows=done)
        return np.concatenate([final_obs, np.where(done[:, None], p, 0.0).astype(np.float32)],
                              axis=1)


class IntentionObservation(EstimateObservation):
    """DQN-YI's state: the flat Kinematics observation and P(yield) of the TV, in [0, 1]; with a
    stream of k TVs, P(yield) of each, TV j's (pair AV-TV j) at column base_dim + j. With
    `aligned`, a (flag, P(yield)) pair per Kinematics row instead (`align_to_rows`). The
    estimator is the intention model's network (`estimators.NetworkEstimator`)."""

    def __init__(self, env: VectorEnv, model: IntentModel, tv_count: int | None = None,
                 aligned: bool = False) -> None:
        if not isinstance(model, IntentModel):
            raise ValueError(f"IntentionObservation needs an IntentModel, got {type(model).__name__}")
        self.model = model
        super().__init__(env, NetworkEstimator(model), tv_count, aligned)


def env_config(env: VectorEnv) -> Mapping[str, Any]:
    """The scenario config of a vector env of either backend (the batch env's `config`, the
    highway-env vector env's first env's)."""
    base = env.unwrapped
    config = getattr(base, "config", None)
    if config is None and getattr(base, "envs", None):
        config = base.envs[0].unwrapped.config
    if config is None:
        raise ValueError(f"{type(base).__name__} has no config: pass config= to the wrapper")
    return config


class BeliefObservation(EstimateObservation):
    """DQN-YI-belief's state: the flat Kinematics observation and the belief filter's P(yield)
    of each TV (`socialdrive.sim.belief.BeliefFilter`, `estimators.BeliefEstimator`), TV j's at
    column base_dim + j (DQN-YI's place for the network's); with `aligned`, a (flag, P(yield))
    pair per Kinematics row, as DQN-YI-aligned's. The filter is updated once per step from
    `info["interaction"]`; an env whose episode ended starts its next one at the prior, and its
    `final_obs` carries the belief after its last step (`BeliefFilter.peek`, the filter of the
    next episode kept)."""

    def __init__(self, env: VectorEnv, tv_count: int | None = None,
                 settings: BeliefSettings | None = None,
                 config: Mapping[str, Any] | None = None, aligned: bool = False) -> None:
        super().__init__(env, BeliefEstimator(settings), tv_count, aligned, config)
        self.filter = self.estimator.filter


def _intention_flag(info: dict[str, Any], n: int, where: str, tv_count: int = 1,
                    rows: np.ndarray | None = None) -> np.ndarray:
    """(n, tv_count): 1 where the TV yields; a stream's from `info["tv_intentions"]` (comma-
    joined), only in `rows` (the others, e.g. final_info's envs that did not end, are 0)."""
    if tv_count == 1:
        if "tv_intention" not in info:
            raise ValueError(f"{where}: the env's info has no 'tv_intention'")
        labels = np.asarray(info["tv_intention"], dtype=object).reshape(n)
        return np.array([1.0 if lab == "yielding" else 0.0 for lab in labels],
                        dtype=np.float32)[:, None]
    if "tv_intentions" not in info:
        raise ValueError(f"{where}: the env's info has no 'tv_intentions'")
    joined = np.asarray(info["tv_intentions"], dtype=object).reshape(n)
    out = np.zeros((n, tv_count), dtype=np.float32)
    for i in range(n) if rows is None else np.flatnonzero(rows):
        labels = str(joined[i]).split(",")
        if len(labels) != tv_count:
            raise ValueError(f"{where}: info['tv_intentions'] of env {i} holds {len(labels)} "
                             f"intentions, expected tv_count={tv_count}")
        out[i] = [1.0 if lab == "yielding" else 0.0 for lab in labels]
    return out


class OracleObservation(_PerTVObservation):
    """Ablation: the flat Kinematics observation and the TV's true intention (1 = yielding); with
    a stream of k TVs, each TV's, TV j's at column base_dim + j. With `aligned`, a (flag,
    intention) pair per Kinematics row instead (`align_to_rows`)."""

    def _current(self, obs, infos):
        flag = _intention_flag(infos, self.num_envs, "Oracle", self.tv_count)
        return np.concatenate([obs, self._extra(flag, infos, "Oracle")], 1)

    def _final(self, final_obs, final_info, done):
        where = "Oracle (final_info)"
        flag = _intention_flag(final_info, self.num_envs, where, self.tv_count, rows=done)
        flag = self._extra(flag, final_info, where, rows=done)
        return np.concatenate([final_obs, np.where(done[:, None], flag, 0.0)], axis=1)


class HistoryObservation(_ExtendedObservation):
    """Ablation: the last `k` flat Kinematics observations, newest first (zeros before start)."""

    def __init__(self, env: VectorEnv, k: int = 4) -> None:
        check_bounds({"k": k}, {"k": POSITIVE_INTEGER}, what="HistoryObservation:")
        self.k = k
        super().__init__(env)
        self._hist = np.zeros((self.num_envs, k, self.base_dim), dtype=np.float32)

    def flat_dim(self) -> int:
        return self.base_dim * self.k

    def _on_reset(self, done):
        self._hist[done] = 0.0

    def _current(self, obs, infos):
        self._hist = np.roll(self._hist, 1, axis=1)
        self._hist[:, 0] = obs
        return self._hist.reshape(self.num_envs, -1).copy()

    def _final(self, final_obs, final_info, done):
        h = np.roll(self._hist, 1, axis=1)
        h[:, 0] = final_obs
        return h.reshape(self.num_envs, -1)


class EstimateWrapper(gym.Wrapper):
    """`EstimateObservation` for one env (`gym.make(socialdrive.ENV_ID)`): the flat Kinematics
    observation and the estimator's P(yield) of each TV (with `aligned`, a (flag, P(yield))
    pair per row), the very numbers the vector wrapper gives env by env. The estimator sees one
    env (`reset(1, tv_count, config)`); a reset marks it fresh."""

    def __init__(self, env: gym.Env, estimator: Any, aligned: bool = False) -> None:
        super().__init__(env)
        if not _is_estimator(estimator):
            raise ValueError(f"EstimateWrapper needs an estimator, got {type(estimator).__name__}")
        config = env.unwrapped.config
        self.tv_count = int(config["tv_count"])
        self.rows_count, self.aligned = int(np.prod(env.observation_space.shape[:1])), aligned
        self.base_dim = int(np.prod(env.observation_space.shape))
        self.estimator, self.keys = estimator, tuple(estimator.keys)
        estimator.reset(1, self.tv_count, config)
        dim = self.base_dim + (2 * self.rows_count if aligned else self.tv_count)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)

    def _observe(self, obs, info, fresh: bool) -> np.ndarray:
        state = _interaction(info, 1, "EstimateWrapper", self.tv_count, self.keys)
        p = checked(self.estimator.estimate(state, np.array([fresh])), (1, self.tv_count),
                    self.estimator)
        if self.aligned:
            p = align_to_rows(p, observed_rows(info, 1, self.rows_count, "EstimateWrapper"))
        flat = np.asarray(obs, dtype=np.float32).reshape(-1)
        return np.concatenate([flat, np.asarray(p, dtype=np.float32).reshape(-1)])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._observe(obs, info, True), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._observe(obs, info, False), reward, terminated, truncated, info
