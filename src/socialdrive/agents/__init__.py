"""Agents: one DQN (flags `double`, `dueling`) and A2C, behind one interface (`Agent`).

The names below are imported on first use (PEP 562), so that the methods' table
(:mod:`socialdrive.agents.methods`, read by the CLI's help texts) does not import torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: Public name -> the submodule that defines it.
_WHERE: dict[str, str] = {
    "A2CAgent": "a2c", "Agent": "base", "DQNAgent": "dqn", "Hyperparams": "hyperparams",
    "TABLE_I": "hyperparams", "METHODS": "methods", "get_method": "methods",
    "load_agent": "methods", "make_agent": "methods",
}
__all__ = ["A2CAgent", "Agent", "DQNAgent", "Hyperparams", "METHODS", "TABLE_I", "get_method",
           "load_agent", "make_agent"]

if TYPE_CHECKING:
    from socialdrive.agents.a2c import A2CAgent
    from socialdrive.agents.base import Agent
    from socialdrive.agents.dqn import DQNAgent
    from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
    from socialdrive.agents.methods import METHODS, get_method, load_agent, make_agent


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
