"""Intention estimators: online, what the AV has observed in, P(yield) of each TV out.

An estimator is anything with

* ``keys``: the interaction-state keys it reads (`sim.constants.INTERACTION_STATE_KEYS` or a
  subset: the AV's and every TV's positions, speeds and accelerations of the last two
  simulation frames, as both backends report them in ``info["interaction"]``);
* ``reset(num_envs, tv_count, config)``: before the first step (``config``: the scenario's);
* ``estimate(state, fresh) -> (num_envs, tv_count)``: P(yield) in [0, 1] at this step;
  ``state`` maps each key to an array, the av_* ones (N,) and the tv_* ones (N, k) (TV j in
  column j); ``fresh`` (N,) bool marks the envs whose episode has just begun (forget them);
* optionally ``peek(state) -> (N, k)``: the estimate after an episode's last step without
  advancing (the observation a learner bootstraps from); by default ``estimate`` with no env
  fresh, for an estimator without memory.

The ones shipped (`ESTIMATORS`, by key): ``network`` (the paper's Bayesian network, or any
intention model: `NetworkEstimator`) and ``belief`` (the belief filter,
`sim.belief.BeliefFilter`). `load_estimator(spec)` takes a key, a packaged model's name or a
model JSON file (a network), or ``module:attribute`` for one of your own (a class, a factory
called with no argument, or an instance). DQN-YI sees an estimator's P(yield) through
`observations.EstimateObservation` (vector envs) or `EstimateWrapper` (one env); `evaluate
--estimator` and `voi --estimator` take the same spec.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from socialdrive.sim.constants import INTERACTION_STATE_KEYS


@runtime_checkable
class YieldEstimator(Protocol):
    keys: tuple[str, ...]

    def reset(self, num_envs: int, tv_count: int, config: Mapping[str, Any]) -> None: ...

    def estimate(self, state: Mapping[str, np.ndarray], fresh: np.ndarray) -> np.ndarray: ...


class NetworkEstimator:
    """P(yield) from an intention model (`intent.IntentModel`: the paper's network, or the RES
    network): its features computed online from the last two frames, pair by pair; no
    memory."""

    def __init__(self, model) -> None:
        # (here, not at the top: agents.observations imports this module)
        from socialdrive.agents.observations import state_keys, yield_probability

        self.model, self._p = model, yield_probability
        self.keys = state_keys(model)

    def reset(self, num_envs: int, tv_count: int, config: Mapping[str, Any]) -> None:
        self.shape = (num_envs, tv_count)

    def estimate(self, state: Mapping[str, np.ndarray], fresh: np.ndarray) -> np.ndarray:
        return np.asarray(self._p(self.model, state)).reshape(self.shape)

    def peek(self, state: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.estimate(state, np.zeros(self.shape[0], dtype=bool))


class BeliefEstimator:
    """The belief filter's P(yield) (`sim.belief.BeliefFilter`): each TV's log-odds of
    yielding, updated at every step from its observed acceleration; back to the prior in a
    fresh env."""

    keys = INTERACTION_STATE_KEYS

    def __init__(self, settings=None) -> None:
        self.settings = settings

    def reset(self, num_envs: int, tv_count: int, config: Mapping[str, Any]) -> None:
        from socialdrive.sim.belief import BeliefFilter, BeliefSettings

        self.filter = BeliefFilter(config, num_envs, tv_count, self.settings or BeliefSettings())

    def estimate(self, state: Mapping[str, np.ndarray], fresh: np.ndarray) -> np.ndarray:
        return self.filter.update(state, fresh)

    def peek(self, state: Mapping[str, np.ndarray]) -> np.ndarray:
        with np.errstate(all="ignore"):
            return self.filter.peek(state)


def _network(model: str | None = None) -> NetworkEstimator:
    from socialdrive.intent import load_default_model

    return NetworkEstimator(load_default_model(model or "sim"))


#: the estimators shipped, by key: a factory of no argument
ESTIMATORS: dict[str, Callable[[], Any]] = {"network": _network, "belief": BeliefEstimator}


def load_estimator(spec: str) -> Any:
    """An estimator from `spec`: a key of `ESTIMATORS`; a packaged model's name (`sim`,
    `ngsim`, `interactive_res`) or a model JSON file: its network; or `module:attribute` (a
    class or factory, called with no argument, or an instance). ValueError naming the spec
    when it is none of these or lacks the interface."""
    from socialdrive.intent.default_models import DEFAULT_MODELS

    if spec in ESTIMATORS:
        out = ESTIMATORS[spec]()
    elif spec in DEFAULT_MODELS:
        out = _network(spec)
    elif spec.endswith(".json") or Path(spec).is_file():
        from socialdrive.intent.model_io import load_model

        if not Path(spec).is_file():
            raise ValueError(f"--estimator {spec}: no such model file")
        out = NetworkEstimator(load_model(spec))
    elif ":" in spec:
        module, _, attr = spec.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"--estimator {spec}: cannot import it ({exc})") from exc
        out = obj
        if isinstance(obj, type) or (callable(obj) and not _is_estimator(obj)):
            try:
                out = obj()
            except Exception as exc:  # a callable that is no factory of one
                raise ValueError(f"--estimator {spec}: is not an estimator (called with no "
                                 f"argument, it raised {type(exc).__name__}: {exc})") from exc
    else:
        raise ValueError(f"--estimator {spec!r}: want one of {', '.join(ESTIMATORS)}, a packaged "
                         f"model ({', '.join(DEFAULT_MODELS)}), a model JSON file or "
                         f"module:attribute")
    if not _is_estimator(out):
        raise ValueError(f"--estimator {spec}: {type(out).__name__} is not an estimator (it "
                         f"needs keys, reset(num_envs, tv_count, config) and "
                         f"estimate(state, fresh); socialdrive.agents.estimators)")
    return out


def _is_estimator(obj: Any) -> bool:
    return all(hasattr(obj, a) for a in ("keys", "reset", "estimate"))


def peek(estimator: Any, state: Mapping[str, np.ndarray], num_envs: int) -> np.ndarray:
    """`estimator.peek(state)`, or `estimate` with no env fresh when it has no `peek`."""
    if hasattr(estimator, "peek"):
        return estimator.peek(state)
    return estimator.estimate(state, np.zeros(num_envs, dtype=bool))


def checked(p: Any, shape: tuple[int, int], who: Any) -> np.ndarray:
    """An estimate as float (N, k) in [0, 1]; ValueError naming the estimator otherwise."""
    arr = np.asarray(p, dtype=np.float64)
    if arr.size != shape[0] * shape[1]:
        raise ValueError(f"estimator {type(who).__name__}: estimate of shape {arr.shape}, want "
                         f"{shape} (envs, TVs)")
    arr = arr.reshape(shape)
    if np.any(~np.isfinite(arr)) or np.any((arr < 0) | (arr > 1)):
        raise ValueError(f"estimator {type(who).__name__}: P(yield) outside [0, 1]")
    return arr


__all__ = ["BeliefEstimator", "ESTIMATORS", "NetworkEstimator", "YieldEstimator",
           "load_estimator"]
