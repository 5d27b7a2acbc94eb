"""highway-env's low-level vehicle models on arrays: the controllers and the bicycle step.

* `steering_control`, `speed_control`: ControlledVehicle's lateral (position -> heading ->
  steering) and longitudinal (proportional) controllers, for a straight lane of heading 0.
* `meta_action`: MDPVehicle + ControlledVehicle's reaction to a DiscreteMetaAction.
* `bicycle_step`: Vehicle.clip_actions and Vehicle.step (kinematic bicycle, crashed vehicles
  brake to a stop with the wheel straight, a pending collision impact moves the vehicle).
"""

from __future__ import annotations

import numpy as np

from socialdrive.sim.batch.road import reachable, wrap_to_pi
from socialdrive.sim.constants import LANE_WIDTH, VEHICLE_LENGTH
from socialdrive.sim.driver_models import not_zero

# highway_env.vehicle.controller.ControlledVehicle's constants (tested equal)
TAU_ACC = 0.6
TAU_HEADING = 0.2
TAU_LATERAL = 0.6
KP_A = 1 / TAU_ACC
KP_HEADING = 1 / TAU_HEADING
KP_LATERAL = 1 / TAU_LATERAL
MAX_STEERING_ANGLE = np.pi / 3
MIN_SPEED = -40.0

LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)


def clip(x, low, high):
    """np.clip(x, low, high) for float arrays, without np.clip's Python overhead (same values)."""
    return np.minimum(np.maximum(x, low), high)


def steering_control(y, heading, speed, target_lane):
    """ControlledVehicle.steering_control toward the centre of `target_lane` (heading 0)."""
    lateral = y - LANE_WIDTH * target_lane
    lateral_speed_command = -KP_LATERAL * lateral
    speed_nz = not_zero(speed)
    heading_command = np.arcsin(clip(lateral_speed_command / speed_nz, -1, 1))
    heading_ref = 0.0 + clip(heading_command, -np.pi / 4, np.pi / 4)
    heading_rate_command = KP_HEADING * wrap_to_pi(heading_ref - heading)
    slip_angle = np.arcsin(clip(VEHICLE_LENGTH / 2 / speed_nz * heading_rate_command, -1, 1))
    steering = np.arctan(2 * np.tan(slip_angle))
    return clip(steering, -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE)


def speed_control(speed, target_speed):
    return KP_A * (target_speed - speed)


def speed_to_index(speed, target_speeds: np.ndarray):
    """MDPVehicle.speed_to_index: the nearest of uniformly spaced target speeds."""
    x = (speed - target_speeds[0]) / (target_speeds[-1] - target_speeds[0])
    return np.clip(np.round(x * (target_speeds.size - 1)), 0, target_speeds.size - 1).astype(np.int64)


def meta_action(action, x, y, speed, target_lane, speed_index, target_speeds: np.ndarray,
                lanes_count: int):
    """New (target_lane, speed_index) after DiscreteMetaAction `action` (N,) of the AV.

    FASTER / SLOWER step from the speed index nearest the *current speed* (not the current set
    point), as MDPVehicle does; a lane change retargets the lane next to the *target* lane if it
    is reachable from the current position.
    """
    n_speeds = target_speeds.size
    current = speed_to_index(speed, target_speeds)
    speed_index = np.where(action == FASTER, np.clip(current + 1, 0, n_speeds - 1),
                           np.where(action == SLOWER, np.clip(current - 1, 0, n_speeds - 1),
                                    speed_index))
    step = np.where(action == LANE_LEFT, -1, np.where(action == LANE_RIGHT, 1, 0))
    candidate = np.clip(target_lane + step, 0, lanes_count - 1)
    ok = (step != 0) & reachable(x, y, candidate)
    return np.where(ok, candidate, target_lane), speed_index


def bicycle_step(x, y, heading, speed, steering, acceleration, crashed, max_speed, dt: float):
    """Vehicle.clip_actions then Vehicle.step's kinematic update (without the impact).

    Returns the new (x, y, heading, speed) and the acceleration actually applied (what
    highway-env leaves in `vehicle.action["acceleration"]`).
    """
    steering = np.where(crashed, 0.0, steering)
    acceleration = np.where(crashed, -1.0 * speed, acceleration)
    acceleration = np.where(speed > max_speed, np.minimum(acceleration, 1.0 * (max_speed - speed)),
                            np.where(speed < MIN_SPEED,
                                     np.maximum(acceleration, 1.0 * (MIN_SPEED - speed)),
                                     acceleration))
    beta = np.arctan(1 / 2 * np.tan(steering))
    x = x + speed * np.cos(heading + beta) * dt
    y = y + speed * np.sin(heading + beta) * dt
    new_heading = heading + speed * np.sin(beta) / (VEHICLE_LENGTH / 2) * dt
    new_speed = speed + acceleration * dt
    return x, y, new_heading, new_speed, steering, acceleration
