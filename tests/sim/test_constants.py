"""The scenario's constants (`socialdrive.sim.constants`) are highway-env's, spelled once."""

from __future__ import annotations

import gymnasium as gym
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import RoadObject

import socialdrive
from socialdrive.sim import constants
from socialdrive.sim.highway.vehicles import ForwardVehicle, TargetVehicle


def test_vehicle_and_road_constants_are_highway_envs():
    assert constants.VEHICLE_LENGTH == Vehicle.LENGTH == AbstractLane.VEHICLE_LENGTH
    assert constants.VEHICLE_WIDTH == Vehicle.WIDTH
    assert constants.LANE_WIDTH == AbstractLane.DEFAULT_WIDTH
    assert constants.MAX_SPEED == Vehicle.MAX_SPEED == ForwardVehicle.MAX_SPEED
    assert constants.TV_MAX_SPEED == TargetVehicle.MAX_SPEED
    assert constants.PERCEPTION_DISTANCE == AbstractEnv.PERCEPTION_DISTANCE
    assert constants.OBSTACLE_LENGTH == RoadObject.LENGTH
    assert constants.OBSTACLE_WIDTH == RoadObject.WIDTH


def test_env_id_is_registered_once():
    assert socialdrive.ENV_ID is constants.ENV_ID == "socialdrive/LaneChange-v0"
    assert gym.spec(constants.ENV_ID).entry_point == "socialdrive.sim.highway.env:LaneChangeEnv"


def test_vehicle_axis():
    assert (constants.AV, constants.FV, constants.TV) == (0, 1, 2)
