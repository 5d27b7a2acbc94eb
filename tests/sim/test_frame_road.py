"""The env's road reads each lane's vehicles once per simulation frame (`FrameRoad`): the
episodes are those of highway-env's own `Road.neighbour_vehicles`, frame by frame, with a lane
change of the FV's, the TVs' stream and the lane end's obstacle among them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from highway_env.road.road import Road

import socialdrive  # noqa: F401  (registers the env)
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.highway.env import FrameRoad


def _traces(config: dict, episodes: int, seed: int) -> list[list[tuple]]:
    env = gym.make(ENV_ID, config=config)
    rng = np.random.default_rng(seed)
    out = []
    try:
        for i in range(episodes):
            env.reset(seed=seed + i)
            done = False
            while not done:
                _, _, term, trunc, _ = env.step(int(rng.integers(0, 5)))
                done = term or trunc
            out.append(list(env.unwrapped.trace))
    finally:
        env.close()
    return out


def test_the_frame_tables_give_the_episodes_of_highway_envs_own_search(monkeypatch):
    built = []
    real = FrameRoad.neighbour_vehicles

    def counting(self, vehicle, lane_index=None):
        before = len(getattr(self, "_tables", {}))
        out = real(self, vehicle, lane_index)
        built.append(len(getattr(self, "_tables", {})) > before)
        return out

    configs = ({"preset": "us101", "duration": 12}, {"preset": "dense", "duration": 8},
               {"fv_speed": [12.0, 20.0], "fv_gap": [10.0, 20.0], "tv_gap": [40.0, 60.0],
                "tv_speed": [20.0, 30.0]})  # a slow, close FV: its MOBIL changes lanes
    monkeypatch.setattr(FrameRoad, "neighbour_vehicles", counting)
    tables = [_traces(c, 2, 11) for c in configs]
    assert any(built) and not all(built)  # tables built, and reused within a frame
    monkeypatch.setattr(FrameRoad, "neighbour_vehicles", Road.neighbour_vehicles)
    assert [_traces(c, 2, 11) for c in configs] == tables  # every vehicle, every frame


def test_outside_a_frames_act_it_is_highway_envs_search():
    """No `frame` (after `act()`): a stale table is not read."""
    env = gym.make(ENV_ID, config={"preset": "us101"})
    try:
        env.reset(seed=3)
        road, av = env.unwrapped.road, env.unwrapped.vehicle
        assert isinstance(road, FrameRoad) and road.frame is None
        road._tables_frame, road._tables = None, {av.lane_index: []}  # a stale, empty table
        assert road.neighbour_vehicles(av) == Road.neighbour_vehicles(road, av)
        assert road.neighbour_vehicles(av)[0] is not None  # the FV ahead
    finally:
        env.close()
