"""The TV driver models by config key (``tv_model``): `register_tv_model` adds one."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from socialdrive.text import shown

#: the default of the config key ``tv_model``: the paper's SVO utility
DEFAULT_TV_MODEL = "svo"

_MODELS: dict[str, type] = {}


def register_tv_model(key: str, cls: type | None = None) -> Any:
    """Register the TV driver model class `cls` (a `TVDriverModel`) under the config value `key`.

    ``register_tv_model("constant", ConstantSpeed)``, or as a class decorator,
    ``@register_tv_model("constant")``; returns the class.  A key already taken by another
    class is refused (ValueError), registering the same class again is a no-op.
    """
    if not isinstance(key, str) or not key:
        raise ValueError(f"a TV model's key must be a non-empty string, got {shown(key)}")

    def add(model: type) -> type:
        for method in ("from_config", "acceleration"):
            if not callable(getattr(model, method, None)):
                raise TypeError(f"TV model {key!r}: {model!r} has no method {method!r} "
                                "(see socialdrive.sim.tv_models.TVDriverModel)")
        if _MODELS.get(key, model) is not model:
            raise ValueError(f"TV model key {key!r} is already registered "
                             f"({_MODELS[key].__qualname__}); registered: {tv_model_names()}")
        _MODELS[key] = model
        return model

    return add if cls is None else add(cls)


def unregister_tv_model(key: str) -> None:
    """Remove `key` from the registry (tests that register a model of their own)."""
    if key == DEFAULT_TV_MODEL:
        raise ValueError(f"the default TV model {key!r} cannot be removed")
    _MODELS.pop(key, None)


def tv_model_names() -> list[str]:
    """The registered keys, sorted."""
    return sorted(_MODELS)


def check_tv_model(key: Any) -> None:
    """ValueError naming the config key ``tv_model`` and the registered ones, unless `key` is one."""
    if not isinstance(key, str) or key not in _MODELS:
        raise ValueError(f"config key 'tv_model' = {shown(key)}; allowed: one of the registered "
                         f"TV driver models {tv_model_names()}")


def tv_model_class(key: str) -> type:
    """The class registered under `key` (ValueError listing the registered ones otherwise)."""
    check_tv_model(key)
    return _MODELS[key]


def make_tv_model(config: Mapping[str, Any]) -> Any:
    """The TV driver model that ``config["tv_model"]`` names, built from the config."""
    return tv_model_class(config["tv_model"]).from_config(config)

