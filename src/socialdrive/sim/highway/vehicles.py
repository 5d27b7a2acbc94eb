"""highway-env vehicle classes of the scenario: the target vehicle (TV) and the forward vehicle (FV).

Their decisions are pure functions shared with the batch backend: IDM and MOBIL in
`socialdrive.sim.driver_models`, the TV's in its driver model (`socialdrive.sim.tv_models`, the
config key ``tv_model``).  These classes only gather the inputs from the road (the TV's
`TVInputs`, with its perception delay) and apply the results.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from socialdrive.sim import driver_models as dm
from socialdrive.sim import tv_model
from socialdrive.sim.constants import TV_MAX_SPEED
from socialdrive.sim.tv_model import TVParams
from socialdrive.sim.tv_models import SVOModel, TVDriverModel, TVInputs


class PureIDMVehicle(IDMVehicle):
    """highway-env's IDMVehicle whose IDM and MOBIL are the pure functions of `driver_models`."""

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        target = getattr(ego_vehicle, "target_speed", 0)
        if ego_vehicle.lane and ego_vehicle.lane.speed_limit is not None:
            target = np.clip(target, 0, ego_vehicle.lane.speed_limit)
        if not front_vehicle:
            return float(dm.idm_acceleration(ego_vehicle.speed, target, self.DELTA))
        return float(dm.idm_acceleration(
            ego_vehicle.speed, target, self.DELTA, has_front=True,
            gap=ego_vehicle.lane_distance_to(front_vehicle), ego_direction=ego_vehicle.direction,
            front_speed=front_vehicle.speed, front_direction=front_vehicle.direction))

    def mobil(self, lane_index) -> bool:
        if self.route and self.route[0][2] is not None:
            return super().mobil(lane_index)  # route-following branch: not used in this scenario
        new_preceding, new_following = self.road.neighbour_vehicles(self, lane_index)
        old_preceding, old_following = self.road.neighbour_vehicles(self)
        return bool(dm.mobil_decision(
            new_following_a=self.acceleration(new_following, new_preceding),
            new_following_pred_a=self.acceleration(new_following, self),
            self_a=self.acceleration(self, old_preceding),
            self_pred_a=self.acceleration(self, new_preceding),
            old_following_a=self.acceleration(old_following, self),
            old_following_pred_a=self.acceleration(old_following, old_preceding),
            politeness=self.POLITENESS, min_gain=self.LANE_CHANGE_MIN_ACC_GAIN,
            max_braking=self.LANE_CHANGE_MAX_BRAKING_IMPOSED))


class ForwardVehicle(PureIDMVehicle):
    """The FV: highway-env's IDM + MOBIL vehicle (its models from `driver_models`)."""


class TargetVehicle(PureIDMVehicle):
    """The TV: keeps its lane; its driver model (the paper's SVO utility by default) decides
    its acceleration from IDM toward its own leader and what it perceives of a merging AV.

    Its intention and SVO are hidden: they show only in its acceleration.
    """

    MAX_SPEED = TV_MAX_SPEED  # highway-env caps vehicles at 40 m/s; the paper's TVs drive at 40-42 m/s

    def __init__(self, road, position, heading: float = 0, speed: float = 0, **kwargs):
        params: TVParams | None = kwargs.pop("params", None)
        kwargs.setdefault("enable_lane_change", False)
        super().__init__(road, position, heading, speed, **kwargs)
        self.params = params
        self.model: TVDriverModel = SVOModel()
        self.av: Vehicle | None = None
        self.need = 0.0
        self._perceived: deque = deque()

    def attach(self, av: Vehicle, params: TVParams, simulation_frequency: float,
               model: TVDriverModel | None = None) -> None:
        """Give the TV the AV to watch, its driver parameters and its driver model (None: svo)."""
        self.av = av
        self.params = params
        self.model = SVOModel() if model is None else model
        delay_frames = int(round(params.reaction_time * simulation_frequency))
        self._perceived = deque(maxlen=delay_frames + 1)

    def _perceive(self, own_front) -> tuple[float, float, float, bool]:
        """Stores the current (need, dx, dv, the AV is the TV's leader `own_front`); returns the
        delayed percept."""
        av, p = self.av, self.params
        lane = self.lane
        av_lane = av.lane
        toward = float(np.sign(lane.position(0, 0)[1] - av_lane.position(0, 0)[1]))
        lat = av_lane.local_coordinates(av.position)[1]
        lateral_offset_toward = lat * toward
        lateral_speed_toward = av.velocity[1] * toward
        front, _ = self.road.neighbour_vehicles(av, av.lane_index)
        has_leader = front is not None
        gap = av.lane_distance_to(front) if has_leader else np.inf
        leader_speed = front.speed if has_leader else 0.0
        constrained = tv_model.is_constrained(gap, av.speed, leader_speed, has_leader, p)
        in_tv_lane = av.lane_index == self.lane_index
        need = tv_model.merge_pressure(
            lateral_offset_toward, lateral_speed_toward, constrained, in_tv_lane, p
        )
        dx = self.lane_distance_to(av)
        dv = float(np.dot(av.velocity, lane.direction) - np.dot(self.velocity, lane.direction))
        self._perceived.append((float(need), float(dx), dv, own_front is av))
        if len(self._perceived) < self._perceived.maxlen:
            return 0.0, float(dx), dv, False  # not yet perceived: no social reaction
        return self._perceived[0]

    def act(self, action: dict | str | None = None) -> None:
        if self.crashed:
            return
        self.follow_road()
        steering = float(np.clip(self.steering_control(self.target_lane_index),
                                 -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE))
        front, rear = self.road.neighbour_vehicles(self, self.lane_index)
        a_idm = self.acceleration(ego_vehicle=self, front_vehicle=front, rear_vehicle=rear)
        if self.av is not None and self.params is not None:
            need, dx, dv, av_was_leader = self._perceive(front)
            self.need = need
            a = float(self.model.acceleration(TVInputs(
                params=self.params, a_idm=a_idm, need=need, dx=dx, dv=dv,
                av_is_leader=front is self.av, av_was_leader=av_was_leader, speed=self.speed,
                vehicle_length=self.LENGTH,
                free_road_idm=lambda: self.acceleration(ego_vehicle=self, front_vehicle=None,
                                                        rear_vehicle=rear))))
        else:
            a = float(a_idm)
        Vehicle.act(self, {"steering": steering,
                           "acceleration": float(np.clip(a, -self.ACC_MAX, self.ACC_MAX))})
