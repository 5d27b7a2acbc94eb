"""The FV's and the TV's decisions on arrays, from the pure models of `driver_models` and `tv_model`.

`fv_act` is IDMVehicle.act (MOBIL's change_lane_policy, then IDM, the minimum over the current and
the target lane while changing lanes); `tv_act` is TargetVehicle.act (IDM toward its own leader,
bent by its SVO toward the merging AV as it perceives it `reaction_time` earlier).  Both read the
state `s` (a `BatchState`) and return the new values for the vehicles that are not crashed.
"""

from __future__ import annotations

import numpy as np

from socialdrive.sim import driver_models as dm
from socialdrive.sim import tv_model
from socialdrive.sim.batch import AV, FV, TV
from socialdrive.sim.batch.dynamics import steering_control
from socialdrive.sim.batch.road import LANE_WIDTH, neighbours, reachable


def idm(s, delta, ego, front):
    """IDMVehicle.acceleration(ego, front) with the caller's exponent `delta`; 0 without an ego.

    ego, front: vehicle indices, int or (N,) arrays, -1 for none.
    """
    rows = s.rows
    ego = np.broadcast_to(ego, rows.shape)
    front = np.broadcast_to(front, rows.shape)
    e, f = np.maximum(ego, 0), np.maximum(front, 0)
    v, x, h = s.v, s.x, s.h
    a = dm.idm_acceleration(
        v[rows, e], s.target_speed[rows, e], delta, has_front=front >= 0,
        gap=x[rows, f] - x[rows, e], ego_heading=h[rows, e], front_speed=v[rows, f],
        front_heading=h[rows, f])
    return np.where(ego >= 0, a, 0.0)


def _mobil(s, i: int, lane, candidate):
    new_preceding, new_following = neighbours(s.x, s.y, i, candidate)
    old_preceding, old_following = neighbours(s.x, s.y, i, lane)
    delta = s.delta[:, i]
    return dm.mobil_decision(
        new_following_a=idm(s, delta, new_following, new_preceding),
        new_following_pred_a=idm(s, delta, new_following, i),
        self_a=idm(s, delta, i, old_preceding),
        self_pred_a=idm(s, delta, i, new_preceding),
        old_following_a=idm(s, delta, old_following, i),
        old_following_pred_a=idm(s, delta, old_following, old_preceding))


def fv_act(s, lanes_count: int):
    """(target_lane, timer, steering, acceleration) of the FV after IDMVehicle.act."""
    i = FV
    alive = ~s.crashed[:, i]
    x, y, h, v = s.x[:, i], s.y[:, i], s.h[:, i], s.v[:, i]
    lane, target = s.lane[:, i], s.target_lane[:, i]
    timer = s.timer[:, i]
    changing = lane != target
    # a lane change under way: abort if another vehicle is already changing into that lane close ahead
    abort = np.zeros_like(alive)
    if changing.any():
        for j in (AV, TV):
            d = s.x[:, j] - x
            d_star = dm.desired_gap(v, h, s.v[:, j], s.h[:, j])
            abort |= ((s.lane[:, j] != target) & (s.target_lane[:, j] == target)
                      & (0 < d) & (d < d_star))
    new_target = np.where(alive & changing & abort, lane, target)
    # otherwise, every LANE_CHANGE_DELAY seconds, MOBIL on each side lane (the right one last)
    due = alive & ~changing & dm.lane_change_due(timer)
    new_timer = np.where(due, 0.0, timer)
    if due.any():
        for side in (-1, 1):
            candidate = lane + side
            valid = (due & (candidate >= 0) & (candidate < lanes_count) & reachable(x, y, candidate)
                     & ~(np.abs(v) < 1))
            if valid.any():
                go = valid & _mobil(s, i, lane, np.clip(candidate, 0, lanes_count - 1))
                new_target = np.where(go, candidate, new_target)
    steering = steering_control(y, h, v, new_target)
    front, _ = neighbours(s.x, s.y, i, lane)
    a = idm(s, s.delta[:, i], i, front)
    if (lane != new_target).any():
        front_t, _ = neighbours(s.x, s.y, i, new_target)
        a = np.where(lane != new_target, np.minimum(a, idm(s, s.delta[:, i], i, front_t)), a)
    a = np.clip(a, -dm.ACC_MAX, dm.ACC_MAX)
    keep = ~alive
    return (new_target, new_timer, np.where(keep, s.steer[:, i], steering),
            np.where(keep, s.acc[:, i], a))


def perceive_now(s, p: tv_model.TVParams):
    """(need, dx, dv) of the AV as the TV sees it at this frame (TargetVehicle._perceive)."""
    lane_av, lane_tv = s.lane[:, AV], s.lane[:, TV]
    toward = np.sign(LANE_WIDTH * lane_tv - LANE_WIDTH * lane_av)
    lateral = s.y[:, AV] - LANE_WIDTH * lane_av
    lateral_speed = s.v[:, AV] * np.sin(s.h[:, AV])
    front, _ = neighbours(s.x, s.y, AV, lane_av)
    has_leader = front >= 0
    f = np.maximum(front, 0)
    gap = np.where(has_leader, s.x[s.rows, f] - s.x[:, AV], np.inf)
    leader_speed = np.where(has_leader, s.v[s.rows, f], 0.0)
    constrained = tv_model.is_constrained(gap, s.v[:, AV], leader_speed, has_leader, p)
    need = tv_model.merge_pressure(lateral * toward, lateral_speed * toward, constrained,
                                   lane_av == lane_tv, p)
    dx = s.x[:, AV] - s.x[:, TV]
    dv = s.v[:, AV] * np.cos(s.h[:, AV]) - s.v[:, TV] * np.cos(s.h[:, TV])
    return need, dx, dv


def tv_act(s, p: tv_model.TVParams):
    """(need, steering, acceleration) of the TV after TargetVehicle.act; pushes its percept."""
    i = TV
    alive = ~s.crashed[:, i]
    steering = steering_control(s.y[:, i], s.h[:, i], s.v[:, i], s.target_lane[:, i])
    front, _ = neighbours(s.x, s.y, i, s.lane[:, i])
    a_idm = idm(s, s.delta[:, i], i, front)
    need_now, dx, dv = perceive_now(s, p)
    # the perception delay: a ring buffer of the last delay_frames + 1 percepts per env
    size = s.percepts.shape[1]
    slot = s.percept_count % size
    rows = s.rows[alive]
    s.percepts[rows, slot[alive]] = np.stack([need_now, dx, dv], axis=-1)[alive]
    s.percept_count = s.percept_count + alive
    full = s.percept_count >= s.delay_frames + 1
    old = s.percepts[s.rows, (s.percept_count - s.delay_frames - 1) % size]
    need = np.where(full, old[:, 0], 0.0)
    dx = np.where(full, old[:, 1], dx)
    dv = np.where(full, old[:, 2], dv)
    a = tv_model.tv_acceleration(p, a_idm, need, dx, dv, dm.VEHICLE_LENGTH)
    a = np.clip(a, -dm.ACC_MAX, dm.ACC_MAX)
    keep = ~alive
    return (np.where(keep, s.need, need), np.where(keep, s.steer[:, i], steering),
            np.where(keep, s.acc[:, i], a))
