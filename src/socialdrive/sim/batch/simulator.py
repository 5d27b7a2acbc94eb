"""`BatchSimulator`: N lane-change episodes stepped in lockstep, exactly as `LaneChangeEnv`.

One policy step = `simulation_frequency / policy_frequency` frames; at each frame the AV, then the
FV, then the TV decide (the AV's meta-action applied at frame 0), then all three move, then the
collision pairs are checked; after every frame the lane-change-completed flag is updated.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim import config as cfg
from socialdrive.sim.actions import check_actions
from socialdrive.sim.batch.collisions import handle_collisions
from socialdrive.sim.batch.drivers import fv_tv_act
from socialdrive.sim.batch.dynamics import (
    bicycle_step,
    meta_action,
    speed_control,
    speed_to_index,
    steering_control,
)
from socialdrive.sim.batch.road import LANE_LENGTH, closest_lane, on_lane
from socialdrive.sim.batch.scenario import check_scenarios
from socialdrive.sim.batch.state import MAX_SPEED, BatchState
from socialdrive.sim.constants import AV, FV, LANE_WIDTH, TV, VEHICLE_LENGTH
from socialdrive.sim.driver_models import initial_timer
from socialdrive.sim.noise import ObservationNoise
from socialdrive.sim.observation import KinematicsObserver
from socialdrive.sim.reward import reward_terms, total_reward
from socialdrive.sim.tv_model import TVParams


class BatchSimulator:
    """The dynamics, reward and observation of N scenarios; resets take injected scenarios."""

    def __init__(self, num_envs: int, config: Mapping[str, Any] | None = None) -> None:
        self.config = cfg.make_config(config)
        c = self.config
        self.n = int(num_envs)
        if self.n < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs!r}")
        self.lanes = c["lanes_count"]
        self.start_lane, self.tv_lane = self.lanes - 1, self.lanes - 2
        self.frames = int(round(c["simulation_frequency"] / c["policy_frequency"]))
        self.dt = 1.0 / c["simulation_frequency"]
        self.target_speeds = np.asarray(c["av_target_speeds"], dtype=float)
        _, high = cfg.range_of("tv_reaction_time", c["tv_reaction_time"])
        self.state = BatchState.empty(self.n, int(round(high * c["simulation_frequency"])) + 1)
        self.intention = np.full(self.n, cfg.PASSING, dtype=object)
        self.svo = np.zeros(self.n)
        self.reaction = np.zeros(self.n)
        self.tv_params = TVParams.from_config(c, self.intention, self.svo, self.reaction)
        self.observer = KinematicsObserver(c["observation"], self.lanes)
        self.noise = ObservationNoise.from_config(c, self.n)  # seeded by the vector env
        self.record = False  # True: keep every frame of the last step in `frame_records`
        self.frame_records: list[dict[str, np.ndarray]] = []

    # ------------------------------------------------------------------ reset
    def reset(self, rows: np.ndarray, scenarios: Mapping[str, Any]) -> None:
        """Start new episodes in envs `rows` from `scenarios` (arrays of len(rows))."""
        rows = np.asarray(rows, dtype=np.int64)
        sc = check_scenarios(scenarios, rows.size)
        c, s = self.config, self.state
        x0 = c["av_x"]
        ys = np.array([LANE_WIDTH * self.start_lane] * 2 + [LANE_WIDTH * self.tv_lane])
        xs = np.stack([np.full(rows.size, float(x0)), x0 + sc["fv_gap"], x0 - sc["tv_gap"]], axis=1)
        s.x[rows] = xs
        s.y[rows] = ys
        s.h[rows] = 0.0
        s.cos_h[rows] = np.cos(0.0)
        s.sin_h[rows] = np.sin(0.0)
        s.v[rows] = np.stack([sc["av_speed"], sc["fv_speed"], sc["tv_speed"]], axis=1)
        lanes = closest_lane(xs, np.broadcast_to(ys, xs.shape), 0.0, self.lanes)
        s.lane[rows] = lanes
        s.target_lane[rows] = lanes
        idx = speed_to_index(sc["av_speed"], self.target_speeds)
        s.speed_index[rows] = idx
        s.target_speed[rows] = np.stack(
            [self.target_speeds[idx], sc["fv_speed"], sc["tv_speed"]], axis=1)
        s.steer[rows] = 0.0
        s.acc[rows] = 0.0
        s.crashed[rows] = False
        s.impact[rows] = 0.0
        s.has_impact[rows] = False
        timer = initial_timer(xs, ys)
        fv_timer = sc.get("fv_timer", timer[:, FV])
        tv_timer = sc.get("tv_timer", timer[:, TV])
        s.timer[rows] = np.stack([np.zeros(rows.size), fv_timer, tv_timer], axis=1)
        s.delta[rows] = np.stack([np.full(rows.size, 4.0), sc["fv_delta"], sc["tv_delta"]], axis=1)
        s.x_prev[rows] = xs
        delay = np.round(sc["tv_reaction_time"] * c["simulation_frequency"]).astype(np.int64)
        s.grow_buffer(int(delay.max()) + 1)
        s.delay_frames[rows] = delay
        s.percept_count[rows] = 0
        s.need[rows] = 0.0
        s.steps[rows] = 0
        s.time[rows] = 0.0
        s.lane_change_completed[rows] = False
        s.x_start[rows] = x0
        self.intention[rows] = sc["tv_intention"]
        self.svo[rows] = sc["tv_svo_deg"]
        self.reaction[rows] = sc["tv_reaction_time"]

    # ------------------------------------------------------------------ dynamics
    def step(self, actions) -> None:
        """One policy step of every env with AV meta-actions `actions` (N,)."""
        actions = check_actions(actions, self.n)  # ValueError naming shape, dtype or value
        if self.record:
            self.frame_records = []
        for frame in range(self.frames):
            self._frame(actions if frame == 0 else None)
        self.state.time = self.state.time + 1 / self.config["policy_frequency"]

    def _frame(self, actions) -> None:
        s, dt = self.state, self.dt
        # decisions, in road order: the AV, the FV, the TV
        if actions is not None:
            s.target_lane[:, AV], s.speed_index = meta_action(
                actions, s.x[:, AV], s.y[:, AV], s.v[:, AV], s.target_lane[:, AV],
                s.speed_index, self.target_speeds, self.lanes)
            s.target_speed[:, AV] = self.target_speeds[s.speed_index]
        acc_av = speed_control(s.v[:, AV], s.target_speed[:, AV])
        fv_target, fv_timer, acc_others, s.need = fv_tv_act(s, self.tv_params, self.lanes)
        s.target_lane[:, FV] = fv_target
        s.timer[:, FV] = fv_timer
        steer = steering_control(s.y, s.h, s.v, s.target_lane)  # all three: toward their target lanes
        acc = np.concatenate([acc_av[:, None], acc_others], axis=1)
        # motion
        s.timer[:, 1:] += dt  # IDMVehicle.step
        s.x_prev = s.x.copy()
        x, y, h, v, s.steer, s.acc = bicycle_step(s.x, s.y, s.h, s.v, steer, acc, s.crashed,
                                                  MAX_SPEED, dt)
        if s.has_impact.any():
            x = x + np.where(s.has_impact, s.impact[..., 0], 0.0)
            y = y + np.where(s.has_impact, s.impact[..., 1], 0.0)
            s.crashed |= s.has_impact
            s.has_impact[:] = False
        s.x, s.y, s.h, s.v = x, y, h, v
        s.cos_h, s.sin_h = np.cos(h), np.sin(h)
        if (x >= LANE_LENGTH - VEHICLE_LENGTH / 2).any():
            raise RuntimeError("a vehicle reached the end of the 10 km road (follow_road not modelled)")
        s.lane = closest_lane(x, y, h, self.lanes)
        handle_collisions(s.x, s.y, s.cos_h, s.sin_h, s.v, s.crashed, s.impact, s.has_impact, dt)
        s.steps += 1
        # the lane change counts as done within 1 m of the new lane's centre
        av_lane = s.lane[:, AV]
        moved = ~s.lane_change_completed & (av_lane != self.start_lane)
        s.lane_change_completed |= moved & (np.abs(s.y[:, AV] - LANE_WIDTH * av_lane) < 1.0)
        if self.record:
            self.frame_records.append({"x": s.x.copy(), "y": s.y.copy(), "heading": s.h.copy(),
                                       "speed": s.v.copy(), "acc": s.acc.copy(),
                                       "lane": s.lane.copy(), "tv_need": s.need.copy(),
                                       "frame": s.steps.copy(),
                                       "lane_change_completed": s.lane_change_completed.copy()})

    # ------------------------------------------------------------------ MDP
    def observe(self, rows: np.ndarray | None = None) -> np.ndarray:
        """Observations of all envs, or of envs `rows` only."""
        s = self.state
        if rows is None:
            return self.observer.observe(*self.noise.apply(s.x, s.y, s.cos_h, s.sin_h, s.v))
        return self.observer.observe(*self.noise.apply(
            s.x[rows], s.y[rows], s.cos_h[rows], s.sin_h[rows], s.v[rows], rows=rows))

    def reward_terms(self) -> dict[str, np.ndarray]:
        s = self.state
        lane = s.lane[:, AV]
        return reward_terms(
            crashed=s.crashed[:, AV], lanes_moved=self.start_lane - lane, lanes_count=self.lanes,
            on_road=on_lane(s.x[:, AV], s.y[:, AV], lane),
            forward_speed=s.v[:, AV] * s.cos_h[:, AV])

    def reward(self, terms: Mapping[str, np.ndarray]) -> np.ndarray:
        return total_reward(terms)

    def reached_destination(self) -> np.ndarray:
        s = self.state
        return s.x[:, AV] - s.x_start >= self.config["destination"]

    def terminated(self) -> np.ndarray:
        return self.state.crashed[:, AV] | self.reached_destination()

    def truncated(self) -> np.ndarray:
        return (self.state.time >= self.config["duration"] - 1e-9) & ~self.terminated()

    def info(self, terms: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        s = self.state
        crashed = s.crashed[:, AV].copy()
        return {
            "speed": s.v[:, AV].copy(),
            "crashed": crashed,
            "lane_change_completed": s.lane_change_completed.copy(),
            "success": s.lane_change_completed & ~crashed,
            "tv_intention": self.intention.copy(),
            "tv_ahead": s.x[:, TV] > s.x[:, AV],
            "reached_destination": self.reached_destination(),
            "reward_terms": {k: np.asarray(v, dtype=float).copy() for k, v in terms.items()},
        }
