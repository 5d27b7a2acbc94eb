"""The vector environment a method trains and is evaluated on: backend + observation variant."""

from __future__ import annotations

import os
from typing import Any

from gymnasium.vector import VectorEnv

from socialdrive.agents.methods import Method
from socialdrive.agents.observations import (
    FlatObservation,
    HistoryObservation,
    IntentionObservation,
    OracleObservation,
)
from socialdrive.features.residual import RES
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


#: the packaged model (`socialdrive.intent.default_models`) of each intention observation, used
#: when no model is given
DEFAULT_MODEL_OF: dict[str, str] = {"intention": "sim", "intention-ngsim": "ngsim",
                                    "intention-res": "interactive_res"}


def resolve_model(method: Method, model: str | os.PathLike[str] | IntentModel | None
                  ) -> IntentModel | None:
    """The intention model a method needs (None for methods that see no P(yield)): `model`
    (a file or a model), else the observation's packaged one (`DEFAULT_MODEL_OF`).

    Raises:
        ValueError: the model's feature set does not fit the method: "intention-res"
            (DQN-YI+RES) needs the RES node (paper+res), the others the paper's four features.
    """
    if not method.observation.startswith("intention"):
        return None
    if isinstance(model, IntentModel):
        resolved, source = model, "the model given"
    elif model is not None:
        resolved, source = load_model(model), f"--model {model}"
    else:
        from socialdrive.intent import load_default_model  # the packaged models

        name = DEFAULT_MODEL_OF.get(method.observation)
        if name is None:
            raise ValueError(f"method {method.name}: unknown observation {method.observation!r}")
        resolved, source = load_default_model(name), f"the packaged model {name!r}"
    wants_res = method.observation == "intention-res"
    if wants_res and RES not in resolved.features:
        raise ValueError(f"method {method.name} needs an intention model with the {RES} node "
                         f"(feature set paper+res), but {source} has feature set "
                         f"{resolved.feature_set!r}; fit one with `socialdrive intent record "
                         f"--features paper+res` then `socialdrive intent fit --features "
                         f"paper+res`, or omit --model for the packaged 'interactive_res'")
    if not wants_res and RES in resolved.features:
        raise ValueError(f"method {method.name} sees the paper's features, but {source} has "
                         f"feature set {resolved.feature_set!r} (with {RES}): that is method "
                         f"DQN-YI+RES")
    return resolved


def wrap_observation(env: VectorEnv, method: Method, model: IntentModel | None) -> VectorEnv:
    kind = method.observation
    if kind == "kinematics":
        return FlatObservation(env)
    if kind.startswith("intention"):
        if model is None:
            raise ValueError(f"method {method.name} needs an intention model")
        return IntentionObservation(env, model)
    if kind == "oracle":
        return OracleObservation(env)
    if kind == "history":
        return HistoryObservation(env, HISTORY_K)
    raise ValueError(f"method {method.name}: unknown observation {kind!r}")


def make_method_env(method: Method, num_envs: int, backend: str = "batch",
                    config: dict[str, Any] | None = None,
                    model: str | os.PathLike[str] | IntentModel | None = None,
                    render_mode: str | None = None) -> VectorEnv:
    return wrap_observation(make_vector_env(num_envs, backend, config, render_mode), method,
                            resolve_model(method, model))
