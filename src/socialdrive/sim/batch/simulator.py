"""`BatchSimulator`: N lane-change episodes stepped in lockstep, exactly as `LaneChangeEnv`.

One policy step = `simulation_frequency / policy_frequency` frames; at each frame the AV, then the
FV, then the TVs decide (the AV's meta-action applied at frame 0), then all V = 2 + tv_count
vehicles move, then the collision pairs are checked; after every frame the lane-change-completed
flag is updated (and, when it turns true, the TV the AV merged in front of is noted).
"""

from __future__ import annotations

import copy as _copy
from collections.abc import Mapping
from dataclasses import fields, replace
from typing import Any

import numpy as np

from socialdrive.sim import config as cfg
from socialdrive.sim.actions import check_actions
from socialdrive.sim.batch.collisions import handle_collisions, handle_obstacle_collisions
from socialdrive.sim.batch.drivers import fv_tv_act
from socialdrive.sim.batch.dynamics import (
    bicycle_step,
    meta_action,
    speed_control,
    speed_to_index,
    steering_control,
)
from socialdrive.sim.batch.road import LANE_LENGTH, closest_lane, on_lane
from socialdrive.sim.batch.scenario import TV_KEYS, check_scenarios
from socialdrive.sim.batch.state import BatchState, max_speeds
from socialdrive.sim.constants import AV, FV, LANE_WIDTH, TV, VEHICLE_LENGTH
from socialdrive.sim.driver_models import initial_timer
from socialdrive.sim.noise import ObservationNoise
from socialdrive.sim.observation import KinematicsObserver
from socialdrive.sim.reward import reward_terms, total_reward
from socialdrive.sim.tv_model import TVParams
from socialdrive.sim.tv_models import make_tv_model

#: info["follower_intention"] before the lane change, or when no TV was behind the AV then
NO_FOLLOWER = "none"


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
        self.tv_count = k = c["tv_count"]
        #: (x, lane) of the obstacle where the AV's start lane ends; None: it never ends
        self.lane_end = (None if c["av_lane_end"] is None
                         else (float(c["av_lane_end"]), self.start_lane))
        self.max_speed = max_speeds(k)
        _, high = cfg.range_of("tv_reaction_time", c["tv_reaction_time"])
        self.state = BatchState.empty(self.n, int(round(high * c["simulation_frequency"])) + 1, k)
        # each TV's hidden intention, SVO and reaction time, (N, k); TVParams holds these arrays
        self.intentions = np.full((self.n, k), cfg.PASSING, dtype=object)
        self.svos = np.zeros((self.n, k))
        self.reactions = np.zeros((self.n, k))
        self.tv_params = TVParams.from_config(c, self.intentions, self.svos, self.reactions)
        self.tv_driver = make_tv_model(c)  # the TVs' driver model (config key tv_model)
        #: per env: the TVs' intentions joined by "," (info["tv_intentions"]); the intention of
        #: the TV the AV merged in front of, "none" before the lane change or without one behind
        self.intentions_joined = np.full(self.n, "", dtype=object)
        self.follower_intention = np.full(self.n, NO_FOLLOWER, dtype=object)
        self.observer = KinematicsObserver(c["observation"], self.lanes)
        #: (n, vehicles_count): the vehicle each row of the last observation shows (-1: none,
        #: -2: the lane end)
        self.obs_rows = np.full((self.n, self.observer.count), -1, dtype=np.int64)
        self.noise = ObservationNoise.from_config(c, self.n)  # seeded by the vector env
        self.record = False  # True: keep every frame of the last step in `frame_records`
        self.frame_records: list[dict[str, np.ndarray]] = []
        #: m/s^2 >= 0, per env: the strongest braking of any TV (max over the TVs and the frames
        #: of -acceleration, crashed TVs left out, 0 if none braked) since the AV's lane-change decision (its target
        #: lane no longer the start lane), this episode: the courtesy endpoint of `socialdrive voi`
        self.tv_brake_max = np.zeros(self.n)
        #: m/s >= 0, per env: the speed the TVs lost to braking since then, summed over the TVs
        #: (the sum over the frames and the TVs of max(0, -acceleration) dt, crashed TVs left
        #: out): the courtesy endpoint of `socialdrive voi`
        self.tv_brake_loss = np.zeros(self.n)
        #: the same two of the episode each env ended at its last reset (read once the vector
        #: env has reset it: its SAME_STEP autoreset comes before the caller sees the step)
        self.ended_tv_brake_max = np.zeros(self.n)
        self.ended_tv_brake_loss = np.zeros(self.n)

    @property
    def intention(self) -> np.ndarray:
        """TV 0's intention (N,), a view of `intentions`."""
        return self.intentions[:, 0]

    @property
    def svo(self) -> np.ndarray:
        """TV 0's SVO (N,), a view of `svos`."""
        return self.svos[:, 0]

    @property
    def reaction(self) -> np.ndarray:
        """TV 0's reaction time (N,), a view of `reactions`."""
        return self.reactions[:, 0]

    # ------------------------------------------------------------------ reset
    def reset(self, rows: np.ndarray, scenarios: Mapping[str, Any]) -> None:
        """Start new episodes in envs `rows` from `scenarios` (arrays of len(rows); the TV keys
        (len(rows), tv_count) for a stream)."""
        rows = np.asarray(rows, dtype=np.int64)
        k = self.tv_count
        sc = check_scenarios(scenarios, rows.size, k)
        for key in TV_KEYS:  # (n, k) on every count
            if key in sc:
                sc[key] = sc[key].reshape(rows.size, k)
        c, s = self.config, self.state
        x0 = c["av_x"]
        ys = np.array([LANE_WIDTH * self.start_lane] * 2 + [LANE_WIDTH * self.tv_lane] * k)
        xs = np.concatenate([np.full((rows.size, 1), float(x0)), x0 + sc["fv_gap"][:, None],
                             x0 - sc["tv_gap"]], axis=1)
        s.x[rows] = xs
        s.y[rows] = ys
        s.h[rows] = 0.0
        s.cos_h[rows] = np.cos(0.0)
        s.sin_h[rows] = np.sin(0.0)
        s.v[rows] = np.concatenate([sc["av_speed"][:, None], sc["fv_speed"][:, None], sc["tv_speed"]],
                                   axis=1)
        s.v_start[rows] = s.v[rows]
        lanes = closest_lane(xs, np.broadcast_to(ys, xs.shape), 0.0, self.lanes)
        s.lane[rows] = lanes
        s.target_lane[rows] = lanes
        idx = speed_to_index(sc["av_speed"], self.target_speeds)
        s.speed_index[rows] = idx
        s.target_speed[rows] = np.concatenate(
            [self.target_speeds[idx][:, None], sc["fv_speed"][:, None], sc["tv_speed"]], axis=1)
        s.steer[rows] = 0.0
        s.acc[rows] = 0.0
        s.crashed[rows] = False
        s.impact[rows] = 0.0
        s.has_impact[rows] = False
        timer = initial_timer(xs, ys)
        fv_timer = sc.get("fv_timer", timer[:, FV])
        tv_timer = sc.get("tv_timer", timer[:, TV:])
        s.timer[rows] = np.concatenate([np.zeros((rows.size, 1)), fv_timer[:, None], tv_timer], axis=1)
        s.delta[rows] = np.concatenate([np.full((rows.size, 1), 4.0), sc["fv_delta"][:, None],
                                        sc["tv_delta"]], axis=1)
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
        self.intentions[rows] = sc["tv_intention"]
        self.svos[rows] = sc["tv_svo_deg"]
        self.reactions[rows] = sc["tv_reaction_time"]
        self.intentions_joined[rows] = [",".join(r) for r in sc["tv_intention"]]
        self.follower_intention[rows] = NO_FOLLOWER
        self.ended_tv_brake_max[rows] = self.tv_brake_max[rows]
        self.ended_tv_brake_loss[rows] = self.tv_brake_loss[rows]
        self.tv_brake_max[rows] = 0.0
        self.tv_brake_loss[rows] = 0.0

    # ------------------------------------------------------------------ copies
    def copy(self, rows=None, reps: int = 1) -> BatchSimulator:
        """A new simulator of len(rows) * reps envs: env r * reps + m is an exact copy of env
        rows[r] (every state array, the hidden intentions, SVOs and reaction times, the episode's
        flags), stepping on independently; this simulator is not touched (the copies' arrays are
        new).  The configuration, the observer and the TV driver model (stateless) are shared;
        the copies' observation noise is off (unseeded): the look-ahead planners never observe."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        reps = int(reps)
        if reps < 1:
            raise ValueError(f"reps must be >= 1, got {reps!r}")
        new = _copy.copy(self)
        new.n = rows.size * reps

        def take(a: np.ndarray) -> np.ndarray:
            return np.repeat(a[rows], reps, axis=0)

        new.state = BatchState(**{f.name: take(getattr(self.state, f.name))
                                  for f in fields(BatchState) if f.name != "rows"},
                               rows=np.arange(new.n))
        new.intentions, new.svos, new.reactions = (take(self.intentions), take(self.svos),
                                                   take(self.reactions))
        new.tv_params = replace(self.tv_params, intention=new.intentions, svo_deg=new.svos,
                                reaction_time=new.reactions)
        new.intentions_joined = take(self.intentions_joined)
        new.follower_intention = take(self.follower_intention)
        new.tv_brake_max, new.tv_brake_loss = take(self.tv_brake_max), take(self.tv_brake_loss)
        new.ended_tv_brake_max = take(self.ended_tv_brake_max)
        new.ended_tv_brake_loss = take(self.ended_tv_brake_loss)
        new.noise = ObservationNoise(n=new.n)
        new.obs_rows = take(self.obs_rows)  # its own: `observe(rows)` writes into it
        new.record, new.frame_records = False, []
        return new

    def set_hidden(self, intentions, svos, reactions, tv_delta, fv_delta) -> None:
        """Replace what the AV cannot observe, in every env: the TVs' intentions, SVOs (deg),
        reaction times (s; the perception delay in frames follows) and IDM exponents, (N, k)
        each, and the FV's IDM exponent (N,).  The TVs' stored percepts stay: a TV whose new
        delay is longer than its history sees no merge pressure yet, as at an episode's start."""
        k, s = self.tv_count, self.state
        self.intentions[:] = np.asarray(intentions, dtype=object).reshape(self.n, k)
        self.svos[:] = np.asarray(svos, dtype=float).reshape(self.n, k)
        self.reactions[:] = np.asarray(reactions, dtype=float).reshape(self.n, k)
        delay = np.round(self.reactions * self.config["simulation_frequency"]).astype(np.int64)
        s.grow_buffer(int(delay.max()) + 1)
        s.delay_frames[:] = delay
        s.delta[:, TV:] = np.asarray(tv_delta, dtype=float).reshape(self.n, k)
        s.delta[:, FV] = np.asarray(fv_delta, dtype=float).reshape(self.n)
        self.intentions_joined[:] = [",".join(r) for r in self.intentions]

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
        fv_target, fv_timer, acc_others, s.need = fv_tv_act(s, self.tv_params, self.tv_driver,
                                                            self.lanes, self.lane_end)
        s.target_lane[:, FV] = fv_target
        s.timer[:, FV] = fv_timer
        steer = steering_control(s.y, s.h, s.v, s.target_lane)  # all three: toward their target lanes
        acc = np.concatenate([acc_av[:, None], acc_others], axis=1)
        # motion
        s.timer[:, 1:] += dt  # IDMVehicle.step
        s.x_prev = s.x.copy()
        x, y, h, v, s.steer, s.acc = bicycle_step(s.x, s.y, s.h, s.v, steer, acc, s.crashed,
                                                  self.max_speed, dt)
        if s.has_impact.any():
            x = x + np.where(s.has_impact, s.impact[..., 0], 0.0)
            y = y + np.where(s.has_impact, s.impact[..., 1], 0.0)
            s.crashed |= s.has_impact
            s.has_impact[:] = False
        s.x, s.y, s.h, s.v = x, y, h, v
        s.cos_h, s.sin_h = np.cos(h), np.sin(h)
        committed = s.target_lane[:, AV] != self.start_lane
        if committed.any():  # the courtesy measures: the TVs' braking since then
            braking = np.maximum(np.where(s.crashed[:, TV:], 0.0, -s.acc[:, TV:]), 0.0)
            np.maximum(self.tv_brake_max, np.where(committed, braking.max(axis=1), 0.0),
                       out=self.tv_brake_max)
            self.tv_brake_loss += np.where(committed, braking.sum(axis=1) * dt, 0.0)
        if (x >= LANE_LENGTH - VEHICLE_LENGTH / 2).any():
            raise RuntimeError("a vehicle reached the end of the 10 km road (follow_road not modelled)")
        s.lane = closest_lane(x, y, h, self.lanes)
        handle_collisions(s.x, s.y, s.cos_h, s.sin_h, s.v, s.crashed, s.impact, s.has_impact, dt)
        if self.lane_end is not None:  # every vehicle against the obstacle, after the pairs
            end_x, end_lane = self.lane_end
            handle_obstacle_collisions(s.x, s.y, s.cos_h, s.sin_h, s.v, s.crashed, s.impact,
                                       s.has_impact, dt, end_x, LANE_WIDTH * end_lane)
        s.steps += 1
        # the lane change counts as done within 1 m of the new lane's centre
        av_lane = s.lane[:, AV]
        moved = ~s.lane_change_completed & (av_lane != self.start_lane)
        done = moved & (np.abs(s.y[:, AV] - LANE_WIDTH * av_lane) < 1.0)
        if done.any():
            self._note_follower(np.flatnonzero(done))
        s.lane_change_completed |= done
        if self.record:
            self.frame_records.append({"x": s.x.copy(), "y": s.y.copy(), "heading": s.h.copy(),
                                       "speed": s.v.copy(), "acc": s.acc.copy(),
                                       "lane": s.lane.copy(), "tv_need": s.need[:, 0].copy(),
                                       "need": s.need.copy(),
                                       "frame": s.steps.copy(),
                                       "lane_change_completed": s.lane_change_completed.copy()})

    def _note_follower(self, rows: np.ndarray) -> None:
        """The intention of the nearest TV behind the AV (centres; the first in road order on
        ties) in envs `rows`, where the lane change has just completed; "none" if none is behind."""
        s = self.state
        tv_x, av_x = s.x[rows, TV:], s.x[rows, AV][:, None]
        behind = tv_x < av_x
        j = np.argmax(np.where(behind, tv_x, -np.inf), axis=1)
        self.follower_intention[rows] = np.where(behind.any(axis=1), self.intentions[rows, j],
                                                 NO_FOLLOWER)

    # ------------------------------------------------------------------ MDP
    def observe(self, rows: np.ndarray | None = None) -> np.ndarray:
        """Observations of all envs, or of envs `rows` only."""
        s = self.state
        objects = (None if self.lane_end is None  # the lane end's obstacle: a row, as highway-env's
                   else ([[self.lane_end[0]]], [[LANE_WIDTH * self.lane_end[1]]]))
        if rows is None:
            obs, self.obs_rows = self.observer.observe_rows(
                *self.noise.apply(s.x, s.y, s.cos_h, s.sin_h, s.v), objects=objects)
            return obs
        obs, shown = self.observer.observe_rows(*self.noise.apply(
            s.x[rows], s.y[rows], s.cos_h[rows], s.sin_h[rows], s.v[rows], rows=rows),
            objects=objects)
        self.obs_rows[rows] = shown
        return obs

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
            "tv_intentions": self.intentions_joined.copy(),
            "follower_intention": self.follower_intention.copy(),
            "tv_ahead": s.x[:, TV] > s.x[:, AV],
            "reached_destination": self.reached_destination(),
            "reward_terms": {k: np.asarray(v, dtype=float).copy() for k, v in terms.items()},
        }
