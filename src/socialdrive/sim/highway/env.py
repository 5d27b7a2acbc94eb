"""`socialdrive/LaneChange-v0`: the paper's lane change on highway-env.

A straight road of `lanes_count` lanes of 4 m (lane 0 leftmost, centres at y = 4 i).  The AV
(an MDPVehicle, the agent) starts in the rightmost lane behind a slower forward vehicle (FV);
a target vehicle (TV) drives behind it in the adjacent lane and, depending on its hidden
intention, yields or passes.  With ``tv_count`` k > 1 a stream of k TVs drives there, TV j
behind TV j-1 at a lognormal time headway, each with its own hidden intention (`env.tvs`;
`env.tv` is TV 0).  See docs/scenario.md for every choice the paper leaves open.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.action import action_factory
from highway_env.envs.common.observation import observation_factory
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.objects import Landmark, Obstacle

from socialdrive.features.residual import lane_leader
from socialdrive.sim import config as cfg
from socialdrive.sim.actions import check_action
from socialdrive.sim.belief import av_lane_leader
from socialdrive.sim.constants import INTERACTION_STATE_KEYS, tv_roles
from socialdrive.sim.highway.observation import FastKinematicObservation
from socialdrive.sim.highway.vehicles import ForwardVehicle, TargetVehicle
from socialdrive.sim.reward import reward_terms, total_reward
from socialdrive.sim.tv_model import TVParams
from socialdrive.sim.tv_models import make_tv_model

#: highway-env's own keys that a user may set (rendering only)
_RENDER_KEYS = {
    "show_trajectories",
    "render_agent",
    "offscreen_rendering",
    "real_time_rendering",
    "manual_control",
}

#: the per-frame trace: one tuple per simulation frame, these fields per vehicle role (then
#: tv_need; a stream's TV j >= 1 follows as role ``tv<j>`` with its fields and ``tv<j>_need``)
TRACE_FIELDS = ("x", "y", "vx", "vy", "heading", "speed", "acc", "lane")
ROLES = ("av", "fv", "tv")

#: the TV keys of `LaneChangeEnv.scenario`: lists of length tv_count when tv_count > 1
STREAM_KEYS = ("tv_intention", "tv_svo_deg", "tv_reaction_time", "tv_gap", "tv_speed", "tv_delta")
#: info["follower_intention"] before the lane change, or when no TV was behind the AV then
NO_FOLLOWER = "none"

#: column of each `<role>_<field>` in a trace tuple (column 0 is t)
_TRACE_INDEX = {f"{r}_{f}": 1 + k * len(TRACE_FIELDS) + j
                for k, r in enumerate(ROLES) for j, f in enumerate(TRACE_FIELDS)}



def _stream_index(j: int, field: str) -> int:
    """Column of `tv<j>_<field>` (a stream's TV j >= 1) in a trace tuple: after t, the three
    roles' fields and tv_need come TV 1's fields, TV 2's, ... (then their needs)."""
    return 1 + len(ROLES) * len(TRACE_FIELDS) + 1 + (j - 1) * len(TRACE_FIELDS) + TRACE_FIELDS.index(field)


NO_ACTION = -1  # info["action"] after a reset (an int, so vector envs can stack it)

LANE_CHANGE_DONE_OFFSET = 1.0  # m: lateral offset from the new lane's centre that counts as done
#: a simulation frame's number, unique in the process (`FrameRoad`'s tables' key)
_FRAMES = itertools.count()


class FrameRoad(Road):
    """highway-env's `Road` whose `neighbour_vehicles`, during one `act()` of a simulation
    frame (the env sets `frame` around it), reads each lane's vehicles from a table built once
    per lane and frame: the same vehicles in the same order with the same longitudinal
    coordinates as highway-env's loop computes on every call (`local_coordinates`, `on_lane`
    with its 1 m margin), so the same leader and follower. No vehicle moves or changes lane
    during `act()` (that is `step()`), so the table holds for the whole `act()`; outside it, and
    with connected lanes searched, it is highway-env's own method."""

    frame: int | None = None

    def neighbour_vehicles(self, vehicle, lane_index=None):
        lane_index = lane_index or vehicle.lane_index
        if self.frame is None or self.neighbour_vehicles_connected_lanes or not lane_index:
            return super().neighbour_vehicles(vehicle, lane_index)
        if getattr(self, "_tables_frame", None) != self.frame:
            self._tables_frame, self._tables = self.frame, {}
        lane = self.network.get_lane(lane_index)
        rows = self._tables.get(lane_index)
        if rows is None:
            rows = []
            for v in self.vehicles + self.objects:
                if isinstance(v, Landmark):
                    continue
                s_v, lat_v = lane.local_coordinates(v.position)
                if lane.on_lane(v.position, s_v, lat_v, margin=1):
                    rows.append((v, s_v))
            self._tables[lane_index] = rows
        s = lane.local_coordinates(vehicle.position)[0]
        s_front = s_rear = v_front = v_rear = None
        for v, s_v in rows:
            if v is vehicle:
                continue
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front, v_front = s_v, v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear, v_rear = s_v, v
        return v_front, v_rear


class LaneChangeEnv(AbstractEnv):
    """The AV must leave the rightmost lane past a TV whose intention it cannot see."""

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        self._overrides: dict[str, Any] = {}
        self.scenario: dict[str, Any] = {}
        self.trace: list[tuple] = []
        self.frame_callback = None  # called after every simulation frame (e.g. to capture video)
        self._last_terms: dict[str, float] | None = None
        super().__init__(config, render_mode)

    # ------------------------------------------------------------------ configuration
    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update({k: (dict(v) if isinstance(v, dict) else v) for k, v in cfg.DEFAULTS.items()})
        config["action"] = {"type": "DiscreteMetaAction",
                            "target_speeds": list(cfg.DEFAULTS["av_target_speeds"])}
        return config

    def configure(self, config: dict | None) -> None:
        config = dict(config or {})
        render = {k: config.pop(k) for k in list(config) if k in _RENDER_KEYS}
        self._overrides.update(config)
        scenario = cfg.make_config(self._overrides)  # validates, applies the preset
        super().configure({**scenario, **render})
        self.config["action"] = {"type": "DiscreteMetaAction",
                                 "target_speeds": list(scenario["av_target_speeds"])}

    def define_spaces(self) -> None:
        obs_config = dict(self.config["observation"])
        if obs_config.pop("type") == "FastKinematics":
            self.observation_type = FastKinematicObservation(self, **obs_config)
        else:
            self.observation_type = observation_factory(self, self.config["observation"])
        self.action_type = action_factory(self, self.config["action"])
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        info["action"] = NO_ACTION  # highway-env puts a randomly sampled action here
        return obs, info

    # ------------------------------------------------------------------ scene
    def _sample(self, key: str) -> float:
        low, high = cfg.range_of(key, self.config[key])
        return float(low if low == high else self.np_random.uniform(low, high))

    def _sample_svo(self, intention: str) -> float:
        if self.config["tv_svo_deg"] is not None:
            return float(self.config["tv_svo_deg"])
        mean = self.config[f"svo_{intention}_mean"]
        std = self.config[f"svo_{intention}_std"]
        return float(np.clip(self.np_random.normal(mean, std), 0.0, 90.0))

    def _extra_tv_draws(self) -> tuple[str, float, float, float, float]:
        """A stream's TV j >= 1: (intention, SVO, headway z, speed, reaction time), drawn in this
        order after TV 0's draws."""
        c = self.config
        u = self.np_random.uniform()
        intention = c["tv_intention"] or (cfg.YIELDING if u < c["p_yield"] else cfg.PASSING)
        svo = self._sample_svo(intention)
        z = float(self.np_random.normal())
        return intention, svo, z, self._sample("tv_speed"), self._sample("tv_reaction_time")

    def _reset(self) -> None:
        c = self.config
        lanes = c["lanes_count"]
        self.road = FrameRoad(
            network=RoadNetwork.straight_road_network(lanes, speed_limit=None),
            np_random=self.np_random,
            record_history=c["show_trajectories"],
        )
        u = self.np_random.uniform()  # always drawn: forcing the intention shifts no other draw
        intention = c["tv_intention"] or (cfg.YIELDING if u < c["p_yield"] else cfg.PASSING)
        svo = self._sample_svo(intention)
        av_speed = self._sample("av_speed")
        fv_gap, fv_speed = self._sample("fv_gap"), self._sample("fv_speed")
        tv_gap, tv_speed = self._sample("tv_gap"), self._sample("tv_speed")
        reaction = self._sample("tv_reaction_time")
        extra = [self._extra_tv_draws() for _ in range(1, c["tv_count"])]  # after TV 0's
        intentions = [intention] + [e[0] for e in extra]
        svos = [svo] + [e[1] for e in extra]
        speeds = [tv_speed] + [e[3] for e in extra]
        reactions = [reaction] + [e[4] for e in extra]
        gaps = [float(g) for g in cfg.stream_gaps(c, [tv_gap], [speeds], [[e[2] for e in extra]])[0]]
        self.start_lane = lanes - 1
        self.tv_lane = lanes - 2
        x0 = c["av_x"]
        net = self.road.network
        av_lane = net.get_lane(("0", "1", self.start_lane))
        tv_lane = net.get_lane(("0", "1", self.tv_lane))
        av = self.action_type.vehicle_class(self.road, av_lane.position(x0, 0), 0.0, av_speed)
        fv = ForwardVehicle(self.road, av_lane.position(x0 + fv_gap, 0), 0.0, fv_speed)
        tvs = [TargetVehicle(self.road, tv_lane.position(x0 - g, 0), 0.0, v)
               for g, v in zip(gaps, speeds, strict=True)]
        fv.randomize_behavior()
        for tv in tvs:  # road order
            tv.randomize_behavior()
        model = make_tv_model(c)
        for tv, i, phi, r in zip(tvs, intentions, svos, reactions, strict=True):
            tv.attach(av, TVParams.from_config(c, i, phi, r), c["simulation_frequency"], model)
            tv.color = (160, 90, 220)
        self.road.vehicles.extend([av, fv, *tvs])
        if c["av_lane_end"] is not None:  # the start lane ends: an obstacle there, as merge-v0
            self.road.objects.append(Obstacle(self.road, av_lane.position(c["av_lane_end"], 0)))
        self.controlled_vehicles = [av]
        self.fv, self.tvs, self.tv = fv, tvs, tvs[0]
        self.tv_intentions = tuple(intentions)
        self.follower_intention = NO_FOLLOWER
        self.follower: int | None = None  # index of that TV in `tvs` (None: none yet)
        self.x_start = x0
        self.lane_change_completed = False
        self.scenario = {
            "tv_intention": intention, "tv_svo_deg": svo, "tv_reaction_time": reaction,
            "av_speed": av_speed, "fv_gap": fv_gap, "fv_speed": fv_speed,
            "tv_gap": tv_gap, "tv_speed": tv_speed,
            "fv_delta": float(fv.DELTA), "tv_delta": float(tvs[0].DELTA),
        }
        if len(tvs) > 1:  # a stream: one value per TV
            self.scenario.update({
                "tv_intention": intentions, "tv_svo_deg": svos, "tv_reaction_time": reactions,
                "tv_gap": gaps, "tv_speed": speeds, "tv_delta": [float(tv.DELTA) for tv in tvs]})
        self.trace = []
        self._last_terms = None  # set by _reward at every step
        self._record_frame()
        if self.frame_callback is not None:
            self.frame_callback()

    # ------------------------------------------------------------------ dynamics
    def step(self, action):
        """highway-env's step, after `check_action` (an int in 0..4; ValueError otherwise)."""
        return super().step(check_action(action))

    def _simulate(self, action=None) -> None:
        frames = int(round(self.config["simulation_frequency"] / self.config["policy_frequency"]))
        dt = 1.0 / self.config["simulation_frequency"]
        for frame in range(frames):
            if action is not None and not self.config["manual_control"] and frame == 0:
                self.action_type.act(action)
            self.road.frame = next(_FRAMES)  # FrameRoad's tables: for this act only
            self.road.act()
            self.road.frame = None
            self.road.step(dt)
            self.steps += 1
            self._update_lane_change()
            self._record_frame()
            if self.frame_callback is not None:
                self.frame_callback()
            elif frame < frames - 1:
                self._automatic_rendering()
        self.enable_auto_render = False

    def _update_lane_change(self) -> None:
        av = self.vehicle
        if not self.lane_change_completed and av.lane_index[2] != self.start_lane:
            lat = av.lane.local_coordinates(av.position)[1]
            self.lane_change_completed = abs(lat) < LANE_CHANGE_DONE_OFFSET
            if self.lane_change_completed:  # the TV it merged in front of: the nearest behind
                behind = [(tv.position[0], i) for i, tv in enumerate(self.tvs)
                          if tv.position[0] < av.position[0]]
                if behind:
                    nearest = max(behind, key=lambda b: b[0])[1]  # the first in road order on ties
                    self.follower = nearest
                    self.follower_intention = self.tv_intentions[nearest]

    def _record_frame(self) -> None:
        t = self.steps / self.config["simulation_frequency"]
        row: list[float] = [t]
        for v in (self.vehicle, self.fv, self.tv, *self.tvs[1:]):
            vx, vy = v.velocity
            row += [v.position[0], v.position[1], vx, vy, v.heading, v.speed,
                    float(v.action["acceleration"]), v.lane_index[2]]
            if v is self.tv:
                row.append(self.tv.need)
        for v in self.tvs[1:]:
            row.append(v.need)
        self.trace.append(tuple(row))

    def interaction_state(self) -> dict[str, float]:
        """The AV's and TV's longitudinal position at the last two simulation frames, and their
        current speed and acceleration: the inputs of `socialdrive.features.interaction.step_features`;
        then RES's inputs (`RES_STATE_KEYS`): the TV's lane leader in the last frame (1.0 / 0.0),
        the gap and the leader's speed (NaN without one), the TV's speed at the first frame.

        Right after a reset there is one frame only, and prev = current.  With a stream
        (`tv_count` k > 1) the tv_* entries are float64 arrays (k,), TV j at index j (the stream
        order); the av_* entries stay floats.
        """
        last = self.trace[-1]
        prev = self.trace[-2] if len(self.trace) > 1 else last
        i = _TRACE_INDEX
        state = {"av_x_prev": prev[i["av_x"]], "av_x": last[i["av_x"]],
                 "av_v": last[i["av_speed"]], "av_a": last[i["av_acc"]]}
        cols = {f: [i[f"tv_{f}"]] + [_stream_index(j, f) for j in range(1, len(self.tvs))]
                for f in ("x", "speed", "acc", "lane")}
        tv = {"tv_x_prev": [prev[c] for c in cols["x"]], "tv_x": [last[c] for c in cols["x"]],
              "tv_v": [last[c] for c in cols["speed"]], "tv_a": [last[c] for c in cols["acc"]],
              **self._res_inputs(last, cols),
              "tv_v0": [self.trace[0][c] for c in cols["speed"]],
              "tv_lane": [float(last[c]) for c in cols["lane"]]}
        state.update(self._belief_inputs(last, cols))
        if len(self.tvs) == 1:
            out = {**state, **{k: v[0] for k, v in tv.items()}}
            return {k: float(out[k]) for k in INTERACTION_STATE_KEYS}
        out = {k: float(v) for k, v in state.items()}
        out.update({k: np.array(v, dtype=np.float64) for k, v in tv.items()})
        return {k: out[k] for k in INTERACTION_STATE_KEYS}

    def _belief_inputs(self, row: tuple, cols: dict[str, list[int]]) -> dict[str, float]:
        """The belief filter's AV-side inputs (`BELIEF_STATE_KEYS` but tv_lane) of a trace row:
        the AV's y, lateral speed (vy), lane, and its own-lane leader among the FV, the TVs and
        the lane end's obstacle (`sim.belief.av_lane_leader`, as the batch backend)."""
        i = _TRACE_INDEX
        xs = np.array([[row[i["fv_x"]], *(row[c] for c in cols["x"])]])
        vs = np.array([[row[i["fv_speed"]], *(row[c] for c in cols["speed"])]])
        lanes = np.array([[row[i["fv_lane"]], *(row[c] for c in cols["lane"])]])
        end = self.config["av_lane_end"]
        has, gap, lead_v = av_lane_leader([row[i["av_x"]]], [row[i["av_lane"]]], xs, vs, lanes,
                                          None if end is None else (float(end), self.start_lane))
        return {"av_y": row[i["av_y"]], "av_vy": row[i["av_vy"]], "av_lane": float(row[i["av_lane"]]),
                "av_has_leader": float(has[0]), "av_leader_gap": float(gap[0]),
                "av_leader_v": float(lead_v[0])}

    @staticmethod
    def _res_inputs(row: tuple, cols: dict[str, list[int]]) -> dict[str, list[float]]:
        """Each TV's lane leader in a trace row, by `features.residual.lane_leader` (the rule
        the batch backend and the recorder's RES use): the nearest vehicle strictly ahead of it
        in its lane among the AV, the FV and the other TVs (the first in that order on a tie)."""
        i = _TRACE_INDEX
        xs = np.array([row[i["av_x"]], row[i["fv_x"]], *(row[c] for c in cols["x"])])
        vs = np.array([row[i["av_speed"]], row[i["fv_speed"]], *(row[c] for c in cols["speed"])])
        lanes = np.array([row[i["av_lane"]], row[i["fv_lane"]], *(row[c] for c in cols["lane"])])
        k = len(cols["x"])
        has, gap, lead_v = lane_leader(xs[2:], lanes[2:], np.tile(xs, (k, 1)),
                                       np.tile(vs, (k, 1)), np.tile(lanes, (k, 1)))
        return {"tv_has_leader": has.astype(np.float64).tolist(), "tv_leader_gap": gap.tolist(),
                "tv_leader_v": lead_v.tolist()}

    def trace_names(self) -> list[str]:
        """The names of a trace tuple's columns: t, `<role>_<field>` and tv_need; a stream's TV
        j >= 1 as `tv<j>_<field>` and `tv<j>_need`."""
        extra = tv_roles(len(self.tvs))[1:]
        return (["t"] + [f"{r}_{f}" for r in ROLES for f in TRACE_FIELDS] + ["tv_need"]
                + [f"{r}_{f}" for r in extra for f in TRACE_FIELDS] + [f"{r}_need" for r in extra])

    def frame_log(self, start: int = 0) -> list[dict[str, float]]:
        """Every simulation frame of the episode so far, by `trace_names`; from frame `start`
        on (a negative `start` counts from the end, as in slicing), so that a caller stepping
        through an episode reads only its new frames."""
        names = self.trace_names()
        return [dict(zip(names, row, strict=True)) for row in self.trace[start:]]

    # ------------------------------------------------------------------ MDP
    def _reward_terms(self) -> dict[str, float]:
        av = self.vehicle
        return reward_terms(
            crashed=av.crashed,
            lanes_moved=self.start_lane - av.lane_index[2],
            lanes_count=self.config["lanes_count"],
            on_road=av.on_road,
            forward_speed=av.speed * np.cos(av.heading),
        )

    def _reward(self, action) -> float:
        self._last_terms = self._reward_terms()  # _info, called next in the same step, reuses them
        return total_reward(self._last_terms)

    def _rewards(self, action) -> dict[str, float]:
        return self._reward_terms()

    def _reached_destination(self) -> bool:
        return self.vehicle.position[0] - self.x_start >= self.config["destination"]

    def _is_terminated(self) -> bool:
        return bool(self.vehicle.crashed or self._reached_destination())

    def _is_truncated(self) -> bool:
        return bool(self.time >= self.config["duration"] - 1e-9 and not self._is_terminated())

    def _info(self, obs, action=None) -> dict:
        av = self.vehicle
        rows = getattr(self.observation_type, "rows", None)  # FastKinematics only
        return {**({} if rows is None else {"obs_rows": rows.copy()}),
            "speed": float(av.speed),
            "crashed": bool(av.crashed),
            "lane_change_completed": bool(self.lane_change_completed),
            "success": bool(self.lane_change_completed and not av.crashed),
            "tv_intention": self.tv_intentions[0],
            "tv_intentions": ",".join(self.tv_intentions),
            "follower_intention": self.follower_intention,
            "tv_ahead": bool(self.tv.position[0] > av.position[0]),
            "reached_destination": bool(self._reached_destination()),
            "reward_terms": self._last_terms or self._reward_terms(),
            "interaction": self.interaction_state(),
            "action": NO_ACTION if action is None else int(action),
        }
