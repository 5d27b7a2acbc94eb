"""Agents: one DQN (flags `double`, `dueling`) and A2C, behind one interface (`Agent`)."""

from socialdrive.agents.a2c import A2CAgent
from socialdrive.agents.base import Agent
from socialdrive.agents.dqn import DQNAgent
from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import METHODS, get_method, load_agent, make_agent

__all__ = ["A2CAgent", "Agent", "DQNAgent", "Hyperparams", "METHODS", "TABLE_I", "get_method",
           "load_agent", "make_agent"]
