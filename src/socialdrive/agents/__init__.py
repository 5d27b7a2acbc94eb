"""Agents: one DQN (flags `double`, `dueling`) and A2C, behind one interface (`Agent`).

The names below are imported on first use (PEP 562), so that the methods' table
(:mod:`socialdrive.agents.methods`, read by the CLI's help texts) does not import torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from socialdrive.lazy import lazy_names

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


__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
