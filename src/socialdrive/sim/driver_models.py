"""IDM and MOBIL as pure functions (scalars or numpy arrays alike): the one source of truth.

The highway-env vehicles of our backend (`socialdrive.sim.highway.vehicles`) call these with scalars;
the batch backend (`socialdrive.sim.batch`) with arrays of shape (N,).  They reproduce
highway-env 1.12's `IDMVehicle.acceleration`, `desired_gap`, `mobil` and the timer of
`change_lane_policy` operation for operation (tests/sim/test_driver_models.py compares them with
stock `IDMVehicle` on random states).  The TV's decision lives in `socialdrive.sim.tv_model`.

Geometry of this scenario: straight parallel lanes along +x starting at x = 0, so the distance
"along the ego's lane" between two vehicles is the difference of their x coordinates.
"""

from __future__ import annotations

import numpy as np

from socialdrive.sim.constants import VEHICLE_LENGTH

# highway_env.vehicle.behavior.IDMVehicle's constants (the same numbers; tested against them)
ACC_MAX = 6.0  # m/s^2
COMFORT_ACC_MAX = 3.0  # m/s^2
COMFORT_ACC_MIN = -5.0  # m/s^2
DISTANCE_WANTED = 5.0 + VEHICLE_LENGTH  # m, jam distance (centre to centre)
TIME_WANTED = 1.5  # s
DELTA = 4.0  # default exponent of the speed term
DELTA_RANGE = (3.5, 4.5)  # randomize_behavior draws the exponent uniformly here
POLITENESS = 0.0
LANE_CHANGE_MIN_ACC_GAIN = 0.2  # m/s^2
LANE_CHANGE_MAX_BRAKING_IMPOSED = 2.0  # m/s^2
LANE_CHANGE_DELAY = 1.0  # s
NOT_ZERO_EPS = 1e-2  # highway_env.utils.not_zero


def not_zero(x, eps: float = NOT_ZERO_EPS):
    """highway_env.utils.not_zero for scalars and arrays: |x| > eps kept, else +-eps."""
    x = np.asarray(x, dtype=float)
    return np.where(np.abs(x) > eps, x, np.where(x >= 0, eps, -eps))


def initial_timer(x, y, delay: float = LANE_CHANGE_DELAY):
    """IDMVehicle's initial MOBIL timer: (x + y) * pi mod delay (deterministic in the position)."""
    return ((np.asarray(x, dtype=float) + np.asarray(y, dtype=float)) * np.pi) % delay


def lane_change_due(timer, delay: float = LANE_CHANGE_DELAY):
    """highway_env.utils.do_every: MOBIL is consulted when the timer exceeds the delay."""
    return delay < np.asarray(timer)


def desired_gap(ego_speed, ego_direction, front_speed, front_direction):
    """IDM's desired gap d* = d0 + v T + v dv / (2 sqrt(a b)), dv projected on the ego's heading.

    The directions are (cos heading, sin heading) pairs (highway-env's `vehicle.direction`).
    """
    ego_speed = np.asarray(ego_speed, dtype=float)
    ce, se = ego_direction
    cf, sf = front_direction
    dvx = ego_speed * ce - front_speed * cf
    dvy = ego_speed * se - front_speed * sf
    dv = dvx * ce + dvy * se
    ab = -COMFORT_ACC_MAX * COMFORT_ACC_MIN
    return DISTANCE_WANTED + ego_speed * TIME_WANTED + ego_speed * dv / (2 * np.sqrt(ab))


def idm_acceleration(ego_speed, ego_target_speed, delta, *, has_front=False, gap=np.inf,
                     ego_direction=(1.0, 0.0), front_speed=0.0, front_direction=(1.0, 0.0)):
    """IDM acceleration of an ego (speed, target speed) with exponent `delta`.

    With a front vehicle (`has_front`), `gap` is its distance along the ego's lane (centre to
    centre) and the interaction term uses `desired_gap` (directions: (cos, sin) of the headings).  An absent ego is the caller's business
    (highway-env returns 0: see `mobil_decision`).
    """
    ego_speed = np.asarray(ego_speed, dtype=float)
    free = COMFORT_ACC_MAX * (
        1 - np.power(np.maximum(ego_speed, 0) / np.abs(not_zero(ego_target_speed)), delta))
    has_front = np.asarray(has_front, dtype=bool)
    if not has_front.any():
        return free
    d_star = desired_gap(ego_speed, ego_direction, front_speed, front_direction)
    safe_gap = np.where(has_front, gap, 1.0)
    interaction = COMFORT_ACC_MAX * np.power(d_star / not_zero(safe_gap), 2)
    return np.where(has_front, free - interaction, free)


def mobil_decision(*, new_following_a, new_following_pred_a, self_a, self_pred_a,
                   old_following_a, old_following_pred_a, politeness: float = POLITENESS,
                   min_gain: float = LANE_CHANGE_MIN_ACC_GAIN,
                   max_braking: float = LANE_CHANGE_MAX_BRAKING_IMPOSED):
    """MOBIL (no route): change lanes if the new follower is not made to brake harder than
    `max_braking` and the acceleration gain (own, plus `politeness` times the followers') is at
    least `min_gain`.  The accelerations of absent vehicles are 0, as in highway-env.
    """
    safe = ~(np.asarray(new_following_pred_a) < -max_braking)
    jerk = self_pred_a - self_a + politeness * (
        new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
    return safe & ~(jerk < min_gain)
