"""Scripted AV policies for demos, tests and sanity baselines: `merge`, `keep` and `random`.

Written once over the state arrays of N envs (`PolicyState`), under both backends: the batch
simulator passes its arrays (`socialdrive.sim.batch.policies.make_batch_policy`), the highway-env
backend presents its vehicles as the same arrays of shape (1, 3)
(`socialdrive.sim.highway.policies.make_policy`).  They read the true vehicle states, a
privileged view of the kinematics, never of the TV's intention.  Actions are DiscreteMetaAction's
indices (`socialdrive.sim.actions`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from socialdrive.sim.actions import ACTION_NAMES, FASTER, IDLE, LANE_LEFT, SLOWER
from socialdrive.sim.constants import AV, FV, TV, VEHICLE_LENGTH

MERGE_GAP = 4.0  # m, bumper gap the merge policy accepts
ACCEPTED_DECEL = 3.0  # m/s^2, braking the merge policy expects of a TV behind it
FV_TTC = 3.0  # s, below this time to collision with the FV the AV slows down
FV_MIN_GAP = 10.0  # m, and below this bumper gap
#: m/s: while changing lanes with the TV behind, the merge policy speeds up (FASTER) below this
#: speed: until it is within 0.5 m/s of the top set point of `av_target_speeds` (30 m/s by
#: default), so that it gets clear of the TV (a fixed number, not read from the config)
HOLD_SPEED_BELOW = 29.5
MIN_SLACK = 1e-6  # m, the floor of the gap beyond MERGE_GAP (no division by zero)

POLICIES = ("merge", "keep", "random")


@dataclass(frozen=True)
class PolicyState:
    """What the scripted policies read, for N envs: (N, 3) arrays over AV, FV, TV."""

    x: np.ndarray  # m, longitudinal position (centre)
    v: np.ndarray  # m/s, speed
    target_lane: np.ndarray  # int, the lane index each vehicle steers to
    start_lane: int  # the AV's starting lane (the same in every env)

    @property
    def n(self) -> int:
        return self.x.shape[0]


#: A scripted policy: the state of N envs -> their actions (N,) int.
PolicyKernel = Callable[[PolicyState], np.ndarray]


def fv_too_close(s: PolicyState) -> np.ndarray:
    """(N,) bool: the FV is within FV_MIN_GAP (bumper gap) or FV_TTC (time to collision)."""
    gap = s.x[:, FV] - s.x[:, AV] - VEHICLE_LENGTH
    closing = s.v[:, AV] - s.v[:, FV]
    ttc = gap / np.where(closing > 0, closing, 1.0)
    return (gap < FV_MIN_GAP) | ((closing > 0) & (ttc < FV_TTC))


def keep_actions(s: PolicyState) -> np.ndarray:
    """Stay in the starting lane; slow down behind the FV instead of running into it."""
    return np.where(fv_too_close(s), SLOWER, IDLE)


def merge_actions(s: PolicyState) -> np.ndarray:
    """Change lanes as soon as the gap allows, in front of the TV or behind it; wait otherwise.

    The gap in front of the TV allows when its bumper gap is at least `MERGE_GAP` and the TV
    could stop closing it by braking at `ACCEPTED_DECEL` (v_rel^2 / 2 (gap - MERGE_GAP) below
    it): the policy trusts the TV to yield, which a yielding TV does and a passing TV does not.
    The gap behind the TV allows when its bumper gap is at least `MERGE_GAP` and it is not
    slower than the AV.  Once changing (the AV's target lane is no longer the start lane) it
    holds speed, speeding up below `HOLD_SPEED_BELOW` while the TV is behind.  It is the
    scripted probe of TV behaviour, not a good driver.
    """
    av_x, tv_x, av_v, tv_v = s.x[:, AV], s.x[:, TV], s.v[:, AV], s.v[:, TV]
    changing = s.target_lane[:, AV] != s.start_lane
    hold = np.where((av_v < HOLD_SPEED_BELOW) & (tv_x < av_x), FASTER, IDLE)
    dx = tv_x - av_x
    dv = tv_v - av_v  # > 0: the TV is faster
    gap = np.abs(dx) - VEHICLE_LENGTH
    slack = np.maximum(gap - MERGE_GAP, MIN_SLACK)
    in_front_ok = (dx < 0) & (gap >= MERGE_GAP) & ((dv <= 0) | (dv * dv / (2 * slack) <= ACCEPTED_DECEL))
    behind_ok = (dx > 0) & (gap >= MERGE_GAP) & (dv >= 0)
    wait = np.where(fv_too_close(s), SLOWER, IDLE)
    return np.where(changing, hold, np.where(in_front_ok | behind_ok, LANE_LEFT, wait))


def random_actions_factory(seed) -> PolicyKernel:
    """Uniformly random actions of N envs from their own generator `default_rng(seed)`."""
    rng = np.random.default_rng(seed)

    def random_actions(s: PolicyState) -> np.ndarray:
        return rng.integers(len(ACTION_NAMES), size=s.n)

    return random_actions


def policy_kernel(name: str, seed=None) -> PolicyKernel:
    """The scripted policy called `name` (ValueError naming the allowed ones otherwise)."""
    if name == "merge":
        return merge_actions
    if name == "keep":
        return keep_actions
    if name == "random":
        return random_actions_factory(seed)
    raise ValueError(f"unknown policy {name!r}; allowed: {list(POLICIES)}")
