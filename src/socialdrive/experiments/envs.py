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


def resolve_model(method: Method, model: str | os.PathLike[str] | IntentModel | None
                  ) -> IntentModel | None:
    """The intention model a method needs (None for methods that see no P(yield))."""
    if not method.observation.startswith("intention"):
        return None
    if isinstance(model, IntentModel):
        return model
    if model is not None:
        return load_model(model)
    from socialdrive.intent import load_default_model  # packaged models (issue 3)

    return load_default_model("ngsim" if method.observation == "intention-ngsim" else "sim")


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
