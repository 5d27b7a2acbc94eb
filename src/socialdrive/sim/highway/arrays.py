"""The highway-env env's vehicles as the kernels' arrays, shape (1, V) (AV, FV, the TVs)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from socialdrive.sim.config import YIELDING
from socialdrive.sim.policies import PolicyState, passer_model


def scenario_vehicles(env) -> tuple:
    """The AV, the FV and the TVs of a `LaneChangeEnv` (wrapped or not), in the arrays' order."""
    base = env.unwrapped
    return (base.vehicle, base.fv, *base.tvs)


def policy_state(env) -> PolicyState:
    """What the scripted policies read, for this one env."""
    vehicles = scenario_vehicles(env)
    return PolicyState(
        x=np.array([[v.position[0] for v in vehicles]]),
        v=np.array([[v.speed for v in vehicles]]),
        target_lane=np.array([[v.target_lane_index[2] for v in vehicles]]),
        start_lane=env.unwrapped.start_lane,
        tv_yields=np.array([[i == YIELDING for i in env.unwrapped.tv_intentions]]),
        passer=passer_model(env.unwrapped.config),
        lane_end=env.unwrapped.config["av_lane_end"],
    )


def kinematics(vehicles: Sequence) -> tuple[np.ndarray, ...]:
    """x, y, cos(heading), sin(heading) and speed of `vehicles`, arrays of shape (1, len(vehicles))."""
    x = np.array([[v.position[0] for v in vehicles]])
    y = np.array([[v.position[1] for v in vehicles]])
    h = np.array([[v.heading for v in vehicles]])
    speed = np.array([[v.speed for v in vehicles]])
    return x, y, np.cos(h), np.sin(h), speed
