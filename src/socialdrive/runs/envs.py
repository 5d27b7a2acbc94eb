"""The vector environment a method trains and is evaluated on: backend + observation variant."""

from __future__ import annotations

import os
from typing import Any

from gymnasium.vector import VectorEnv

from socialdrive.agents.methods import Method, ObservationKind, method_of_feature_set
from socialdrive.agents.observations import (
    BeliefObservation,
    EstimateObservation,
    FlatObservation,
    HistoryObservation,
    IntentionObservation,
    OracleObservation,
)
from socialdrive.features.evidence import DEFAULT_FEATURE_SET, feature_names
from socialdrive.intent.model import IntentModel
from socialdrive.intent.model_io import load_model
from socialdrive.sim import config as sim_config
from socialdrive.sim.vector import BACKENDS, make_vec

HISTORY_K = 4  # policy steps (2 s) the history ablation sees


def make_vector_env(num_envs: int, backend: str = "batch",
                    config: dict[str, Any] | None = None,
                    render_mode: str | None = None) -> VectorEnv:
    """`num_envs` scenarios in lockstep (SAME_STEP autoreset): `socialdrive.make_vec`."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
    cfg = dict(config or {})
    sim_config.make_config(cfg)  # validate once, with a clear error, before building N envs
    return make_vec(num_envs, backend, cfg, render_mode=render_mode)


def _features_phrase(feature_set: str) -> str:
    names = ", ".join(feature_names(feature_set))
    if feature_set == DEFAULT_FEATURE_SET:
        return f"the paper's features ({names})"
    return f"the features of feature set {feature_set!r} ({names})"


def resolve_model(method: Method, model: str | os.PathLike[str] | IntentModel | None
                  ) -> IntentModel | None:
    """The intention model a method needs (None for methods that see no P(yield)): `model`
    (a file or a model), else the observation's packaged one (its `default_model`).

    Raises:
        ValueError: the model's feature set is not the observation's `feature_set` (DQN-YI+RES
            needs the RES node, paper+res; the others the paper's four features), naming the
            nodes it lacks or the method its feature set is for.
    """
    spec = method.observation
    if not spec.sees_intention:
        return None
    if isinstance(model, IntentModel):
        resolved, source = model, "the model given"
    elif model is not None:
        resolved, source = load_model(model), f"--model {model}"
    else:
        from socialdrive.intent import load_default_model  # the packaged models

        resolved = load_default_model(spec.default_model)
        source = f"the packaged model {spec.default_model!r}"
    if resolved.feature_set == spec.feature_set:
        return resolved
    lacks = [n for n in spec.features if n not in resolved.features]
    if lacks:
        nodes = ", ".join(lacks)
        raise ValueError(f"method {method.name} needs an intention model with the {nodes} "
                         f"node{'s' if len(lacks) > 1 else ''} (feature set "
                         f"{spec.feature_set}), but {source} has feature set "
                         f"{resolved.feature_set!r}; fit one with `socialdrive intent record "
                         f"--features {spec.feature_set}` then `socialdrive intent fit "
                         f"--features {spec.feature_set}`, or omit --model for the packaged "
                         f"{spec.default_model!r}")
    extra = ", ".join(n for n in resolved.features if n not in spec.features)
    other = method_of_feature_set(resolved.feature_set)
    raise ValueError(f"method {method.name} sees {_features_phrase(spec.feature_set)}, but "
                     f"{source} has feature set {resolved.feature_set!r} (with {extra})"
                     + (f": that is method {other.name}" if other is not None else ""))


def wrap_observation(env: VectorEnv, method: Method, model: IntentModel | None,
                     estimator: Any = None) -> VectorEnv:
    """`env` with `method`'s observation; `estimator` (`agents.estimators`): for a method that
    shows P(yield) (DQN-YI, DQN-YI-belief and their aligned forms), the estimator whose P(yield)
    it sees in place of its own."""
    kind = method.observation.kind
    if estimator is not None:
        if not method.observation.shows_p_yield:
            raise ValueError(f"--estimator: method {method.name} sees no P(yield) (give a "
                             f"DQN-YI method)")
        return EstimateObservation(env, estimator, aligned=method.observation.aligned)
    if kind is ObservationKind.KINEMATICS:
        return FlatObservation(env)
    if kind is ObservationKind.INTENTION:
        if model is None:
            raise ValueError(f"method {method.name} needs an intention model")
        return IntentionObservation(env, model, aligned=method.observation.aligned)
    if kind is ObservationKind.ORACLE:
        return OracleObservation(env, aligned=method.observation.aligned)
    if kind is ObservationKind.BELIEF:
        return BeliefObservation(env, aligned=method.observation.aligned)
    if kind is ObservationKind.HISTORY:
        return HistoryObservation(env, HISTORY_K)
    raise ValueError(f"method {method.name}: unknown observation {kind!r}")


def make_method_env(method: Method, num_envs: int, backend: str = "batch",
                    config: dict[str, Any] | None = None,
                    model: str | os.PathLike[str] | IntentModel | None = None,
                    render_mode: str | None = None, estimator: Any = None) -> VectorEnv:
    return wrap_observation(make_vector_env(num_envs, backend, config, render_mode), method,
                            None if estimator is not None else resolve_model(method, model),
                            estimator)
