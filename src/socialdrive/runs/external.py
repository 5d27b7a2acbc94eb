"""Policies written outside the package, scored as the project's own rows are.

`as_policy(obj)` turns what a user has into something with `act(obs, deterministic=True)`, the
interface `evaluate.evaluate_policy` calls on N envs' observations at once:

* an `Agent` (ours), or anything with `act`: as it is;
* a Stable-Baselines3 model (anything with `predict`): its ``predict(obs, deterministic=True)``;
* a callable: ``policy(obs) -> actions``, obs the vector env's (N, ...) observations, actions
  N ints (DiscreteMetaAction: 0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT, 3 FASTER, 4 SLOWER).

`load_policy_spec(text)` reads the command line's ``--policy``: ``module:attribute`` (an
importable module's callable, model or agent, or a zero-argument factory named with ``()``), or
a Stable-Baselines3 ``.zip`` (its algorithm read from the file). `score` evaluates any of them
on the project's evaluation episodes, with the same endpoints and intervals as Table II's rows.
"""

from __future__ import annotations

import importlib
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: Stable-Baselines3's algorithms a .zip may hold, by the name its `data` records
SB3_ALGORITHMS = ("DQN", "PPO", "A2C", "QRDQN")


class _Predicting:
    def __init__(self, model: Any) -> None:
        self.model = model

    def act(self, obs, deterministic: bool = True):
        x = np.asarray(obs, dtype=np.float32)
        shape = tuple(getattr(getattr(self.model, "observation_space", None), "shape", ()) or ())
        if shape and x.shape[1:] != shape and int(np.prod(x.shape[1:])) == int(np.prod(shape)):
            x = x.reshape(x.shape[0], *shape)  # a model trained on flat (or unflat) rows
        actions, _ = self.model.predict(x, deterministic=deterministic)
        return np.asarray(actions).reshape(-1)


class _Calling:
    def __init__(self, fn: Callable[[np.ndarray], Any]) -> None:
        self.fn = fn

    def act(self, obs, deterministic: bool = True):
        actions = np.asarray(self.fn(obs))
        n = np.asarray(obs).shape[0]
        if actions.shape not in ((n,), (n, 1)) or not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(f"a policy callable must return {n} integer actions for {n} "
                             f"observations, got an array of shape {actions.shape} and dtype "
                             f"{actions.dtype}")
        return actions.reshape(n)


def as_policy(obj: Any) -> Any:
    """`obj` as something with `act(obs, deterministic=True)` (module docstring)."""
    if hasattr(obj, "act"):
        return obj
    if hasattr(obj, "predict"):
        return _Predicting(obj)
    if callable(obj):
        return _Calling(obj)
    raise ValueError(f"not a policy: {obj!r} has no act or predict and is not callable")


def load_policy_spec(text: str) -> Any:
    """The policy `--policy` names: ``module:attribute`` or an SB3 ``.zip`` (ValueError naming
    what is wrong: no such module, attribute or file, or a .zip of no known algorithm)."""
    if text.endswith(".zip"):
        return as_policy(_load_sb3(Path(text)))
    module, sep, attr = text.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"--policy {text!r}: give module:attribute (an importable callable, "
                         f"SB3 model or agent) or an SB3 model's .zip")
    factory = attr.endswith("()")
    name = attr[:-2] if factory else attr
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"--policy {text!r}: cannot import {module!r} ({exc})") from exc
    if not hasattr(mod, name):
        raise ValueError(f"--policy {text!r}: module {module!r} has no attribute {name!r}")
    obj = getattr(mod, name)
    return as_policy(obj() if factory else obj)


def _load_sb3(path: Path) -> Any:
    if not path.is_file():
        raise ValueError(f"--policy {path}: no such file")
    try:
        with zipfile.ZipFile(path) as z:
            data = z.read("data").decode("utf-8", "replace")
    except (zipfile.BadZipFile, KeyError) as exc:
        raise ValueError(f"--policy {path}: not a Stable-Baselines3 model file ({exc})") from exc
    import stable_baselines3 as sb3

    for name in SB3_ALGORITHMS:
        if f"stable_baselines3.{name.lower()}." in data and hasattr(sb3, name):
            return getattr(sb3, name).load(str(path), device="cpu")
    raise ValueError(f"--policy {path}: its algorithm is none of {', '.join(SB3_ALGORITHMS)}")


def score(policy: Any, preset: str | None = None, episodes: int = 5000, num_envs: int = 100,
          backend: str = "batch", config: dict[str, Any] | None = None,
          observation: str = "DQN", model: str | None = None,
          progress: bool = False, estimator: Any = None) -> dict[str, float]:
    """Evaluate any policy (`as_policy`) on the project's evaluation episodes: the same
    episodes, endpoints and intervals as a Table II row (collision, success and neither rates
    with Wilson 95 %, mean reward and speed with bootstrap 95 %). `observation` names the
    method whose observation the policy sees (DQN: the Kinematics rows; DQN-YI: plus P(yield);
    `model` its intention model, or `estimator` any intention estimator: an object or a spec of
    `agents.estimators.load_estimator`)."""
    from socialdrive.runs.evaluate import evaluate_policy, summarise

    env_config = dict(config or {})
    if preset is not None:
        env_config = {"preset": preset, **env_config}
    if isinstance(estimator, str):
        from socialdrive.agents.estimators import load_estimator

        estimator = load_estimator(estimator)
    rows = evaluate_policy(as_policy(policy), observation, episodes, num_envs, backend,
                           env_config, model, progress=progress, estimator=estimator)
    return summarise(rows)


__all__ = ["SB3_ALGORITHMS", "as_policy", "load_policy_spec", "score"]
