"""Helpers shared by the simulator tests."""

from __future__ import annotations

import gymnasium as gym

import socialdrive  # noqa: F401  (registers the environment)
from socialdrive.sim.constants import ENV_ID


def make_env(**config):
    return gym.make(ENV_ID, config=config)
