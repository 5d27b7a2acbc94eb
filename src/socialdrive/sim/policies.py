"""Scripted AV policies for demos, tests and sanity baselines: `merge`, `keep` and `random`.

They read the true vehicle states from the unwrapped environment (a privileged view of the
kinematics, never of the TV's intention).  Action indices are DiscreteMetaAction's:
0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT, 3 FASTER, 4 SLOWER.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)

MERGE_GAP = 4.0  # m, bumper gap the merge policy accepts
ACCEPTED_DECEL = 3.0  # m/s^2, braking the merge policy expects of a TV behind it
FV_TTC = 3.0  # s, below this time to collision with the FV the AV slows down
FV_MIN_GAP = 10.0  # m, and below this bumper gap


def _fv_too_close(env) -> bool:
    av, fv = env.vehicle, env.fv
    gap = fv.position[0] - av.position[0] - av.LENGTH
    closing = av.speed - fv.speed
    return gap < FV_MIN_GAP or (closing > 0 and gap / closing < FV_TTC)


def keep_policy(env, obs=None) -> int:
    """Stay in the starting lane; slow down behind the FV instead of running into it."""
    return SLOWER if _fv_too_close(env) else IDLE


def merge_policy(env, obs=None) -> int:
    """Change lanes as soon as the gap allows, in front of the TV or behind it; wait otherwise.

    The gap in front of the TV allows when its bumper gap is at least `MERGE_GAP` and the TV
    could stop closing it by braking at `ACCEPTED_DECEL` (v_rel^2 / 2 (gap - MERGE_GAP) below
    it): the policy trusts the TV to yield, which a yielding TV does and a passing TV does not.
    The gap behind the TV allows when its bumper gap is at least `MERGE_GAP` and it is not
    slower than the AV.  It is the scripted probe of TV behaviour, not a good driver.
    """
    av, tv = env.vehicle, env.tv
    if av.target_lane_index[2] != env.start_lane:  # changing or changed: hold speed
        return FASTER if av.speed < 29.5 and tv.position[0] < av.position[0] else IDLE
    dx = tv.position[0] - av.position[0]
    dv = tv.speed - av.speed  # > 0: the TV is faster
    gap = abs(dx) - av.LENGTH
    if dx < 0 and gap >= MERGE_GAP:
        slack = max(gap - MERGE_GAP, 1e-6)
        in_front_ok = dv <= 0 or dv * dv / (2 * slack) <= ACCEPTED_DECEL
    else:
        in_front_ok = False
    behind_ok = dx > 0 and gap >= MERGE_GAP and dv >= 0
    if in_front_ok or behind_ok:
        return LANE_LEFT
    return SLOWER if _fv_too_close(env) else IDLE


def random_policy_factory(seed: int | None) -> Callable:
    """Uniformly random actions from their own seeded generator."""
    rng = np.random.default_rng(seed)

    def random_policy(env, obs=None) -> int:
        return int(rng.integers(5))

    return random_policy


POLICIES = ("merge", "keep", "random")


def make_policy(name: str, seed: int | None = None) -> Callable:
    """The scripted policy called `name` (ValueError naming the allowed ones otherwise)."""
    if name == "merge":
        return merge_policy
    if name == "keep":
        return keep_policy
    if name == "random":
        return random_policy_factory(seed)
    raise ValueError(f"unknown policy {name!r}; allowed: {list(POLICIES)}")
