"""The FV's and the TV's decisions on arrays, from the pure models of `driver_models` and the TV
driver model (`socialdrive.sim.tv_models`).

`fv_tv_act` is IDMVehicle.act for the FV (MOBIL's change_lane_policy, then IDM, the minimum over
the current and the target lane while changing lanes) and TargetVehicle.act for each of the k
TVs of a stream at once (their arrays (N, k)): IDM toward its own leader and the AV as it
perceived it `reaction_time` earlier, gathered into one `TVInputs`, decided by the configured
TV driver model.  Both read the
state `s` (a `BatchState`) and return the new values for the vehicles that are not crashed.
Several neighbour searches and IDM evaluations are stacked into one call each (fewer numpy calls).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from socialdrive.sim import driver_models as dm
from socialdrive.sim import tv_model
from socialdrive.sim.batch.dynamics import clip
from socialdrive.sim.batch.road import neighbours, own_lane_fronts, reachable
from socialdrive.sim.constants import AV, FV, LANE_WIDTH, TV, VEHICLE_LENGTH
from socialdrive.sim.tv_models import TVDriverModel, TVInputs


@dataclass
class WithLaneEnd:
    """The state's vehicle arrays (N, V) with the lane end's obstacle as column V: what
    `Road.neighbour_vehicles` scans (the road's vehicles, then its objects) and IDM reads of a
    leader (an Obstacle: speed 0, heading 0).  `vehicles` = V: an obstacle ego has no IDM."""

    x: np.ndarray
    y: np.ndarray
    v: np.ndarray
    cos_h: np.ndarray
    sin_h: np.ndarray
    target_speed: np.ndarray
    delta: np.ndarray
    lane: np.ndarray
    vehicles: int

    @classmethod
    def of(cls, s, x_end: float, lane: int) -> WithLaneEnd:
        def pad(a, value):
            return np.concatenate([a, np.full((a.shape[0], 1), value, dtype=a.dtype)], axis=1)
        return cls(x=pad(s.x, x_end), y=pad(s.y, LANE_WIDTH * lane), v=pad(s.v, 0.0),
                   cos_h=pad(s.cos_h, 1.0), sin_h=pad(s.sin_h, 0.0),
                   target_speed=pad(s.target_speed, 0.0), delta=pad(s.delta, 0.0),
                   lane=pad(s.lane, lane), vehicles=s.x.shape[1])


def idm(s, rows, delta, ego, front):
    """IDMVehicle.acceleration(ego, front) in envs `rows` with the caller's exponent `delta`.

    ego, front: (M,) vehicle indices, -1 for none (no ego: 0, as highway-env); `s` a
    `BatchState` or a `WithLaneEnd` (its obstacle as an ego: 0, not a Vehicle).
    """
    size = s.x.shape[1]
    e, f = rows * size + np.maximum(ego, 0), rows * size + np.maximum(front, 0)
    v, x, c, sn = s.v.ravel(), s.x.ravel(), s.cos_h.ravel(), s.sin_h.ravel()
    a = dm.idm_acceleration(
        v.take(e), s.target_speed.ravel().take(e), delta, has_front=front >= 0,
        gap=x.take(f) - x.take(e), ego_direction=(c.take(e), sn.take(e)), front_speed=v.take(f),
        front_direction=(c.take(f), sn.take(f)))
    if isinstance(s, WithLaneEnd):
        return np.where((ego >= 0) & (ego < s.vehicles), a, 0.0)
    return np.where(ego >= 0, a, 0.0)


def _mobil(s, rows, lane, candidate):
    """IDMVehicle.mobil of the FV toward `candidate` lanes, in envs `rows`."""
    m = rows.size
    i = np.full(m, FV)
    new_preceding, new_following = neighbours(s.x, s.y, FV, candidate, rows=rows)
    old_preceding, old_following = neighbours(s.x, s.y, FV, lane, rows=rows)
    egos = np.concatenate([new_following, new_following, i, i, old_following, old_following])
    fronts = np.concatenate([new_preceding, i, old_preceding, new_preceding, i, old_preceding])
    a = idm(s, np.tile(rows, 6), np.tile(s.delta[rows, FV], 6), egos, fronts).reshape(6, m)
    return dm.mobil_decision(new_following_a=a[0], new_following_pred_a=a[1], self_a=a[2],
                             self_pred_a=a[3], old_following_a=a[4], old_following_pred_a=a[5])


def fv_target_lane(s, lanes_count: int, own_front, search=None):
    """(target_lane, timer) of the FV after IDMVehicle.change_lane_policy.

    `own_front`: the FV's leader in its current lane (-1 if none); `search`: the arrays MOBIL's
    neighbour searches and IDM read (the state, or a `WithLaneEnd`; None: the state).  Without one MOBIL cannot
    recommend a change (its own gain is IDM with the new leader minus free-road IDM, never
    positive), so it is evaluated only where the FV has a leader; the decisions are the same.
    """
    i = FV
    alive = ~s.crashed[:, i]
    x, v = s.x[:, i], s.v[:, i]
    lane, target = s.lane[:, i], s.target_lane[:, i]
    timer = s.timer[:, i]
    changing = lane != target
    new_target = target
    # a lane change under way: abort if another vehicle is already changing into that lane close ahead
    if changing.any():
        abort = np.zeros_like(alive)
        for j in (j for j in range(s.x.shape[1]) if j != i):  # every other vehicle
            d = s.x[:, j] - x
            d_star = dm.desired_gap(v, (s.cos_h[:, i], s.sin_h[:, i]), s.v[:, j],
                                    (s.cos_h[:, j], s.sin_h[:, j]))
            abort |= ((s.lane[:, j] != target) & (s.target_lane[:, j] == target)
                      & (0 < d) & (d < d_star))
        new_target = np.where(alive & changing & abort, lane, target)
    # otherwise, every LANE_CHANGE_DELAY seconds, MOBIL on each side lane (the right one last)
    due = alive & ~changing & dm.lane_change_due(timer)
    new_timer = np.where(due, 0.0, timer)
    if (due & (own_front >= 0)).any():
        rows = np.flatnonzero(due & (own_front >= 0))
        sub_lane, sub_target = lane[rows], new_target[rows].copy()
        for side in (-1, 1):
            candidate = sub_lane + side
            valid = ((candidate >= 0) & (candidate < lanes_count)
                     & reachable(s.x[rows, i], s.y[rows, i], candidate) & ~(np.abs(s.v[rows, i]) < 1))
            if valid.any():
                go = valid & _mobil(search or s, rows, sub_lane,
                                    np.clip(candidate, 0, lanes_count - 1))
                sub_target = np.where(go, candidate, sub_target)
        new_target = new_target.copy()
        new_target[rows] = sub_target
    return new_target, new_timer


def perceived_now(s, p: tv_model.TVParams, av_front, search=None):
    """(need, dx, dv) of the AV as each TV sees it at this frame (TargetVehicle._perceive), (N, k).

    `search`: the arrays the AV's leader `av_front` indexes (a `WithLaneEnd`; None: the state's)."""
    lane_av, lane_tv = s.lane[:, AV:AV + 1], s.lane[:, TV:]
    toward = np.sign(LANE_WIDTH * lane_tv - LANE_WIDTH * lane_av)
    lateral = (s.y[:, AV] - LANE_WIDTH * s.lane[:, AV])[:, None]
    lateral_speed = (s.v[:, AV] * s.sin_h[:, AV])[:, None]
    has_leader = av_front >= 0
    f = np.maximum(av_front, 0)
    lead = search or s
    gap = np.where(has_leader, lead.x[s.rows, f] - s.x[:, AV], np.inf)
    leader_speed = np.where(has_leader, lead.v[s.rows, f], 0.0)
    constrained = tv_model.is_constrained(gap, s.v[:, AV], leader_speed, has_leader, p)
    need = tv_model.merge_pressure(lateral * toward, lateral_speed * toward, constrained[:, None],
                                   lane_av == lane_tv, p)
    dx = s.x[:, AV:AV + 1] - s.x[:, TV:]
    dv = (s.v[:, AV] * s.cos_h[:, AV])[:, None] - s.v[:, TV:] * s.cos_h[:, TV:]
    return need, dx, dv


@cache
def _egos(n: int, size: int, target: bool) -> np.ndarray:
    """The IDM egos of `fv_tv_act`, each repeated over the n envs: the FV, the TVs, and the FV
    again (toward its target lane's leader) if `target`."""
    return np.repeat(np.array([FV, *range(TV, size)] + [FV] * target), n)


@cache
def _tiled_rows(n: int, m: int) -> np.ndarray:
    return np.tile(np.arange(n), m)


_PERCEPT = np.dtype((np.void, 4 * 8))  # one percept (need, dx, dv, leader) of float64


@cache
def _ring_base(n: int, size: int, k: int) -> np.ndarray:
    return np.arange(n)[:, None] * (size * k) + np.arange(k)[None, :]


def delayed_percept(s, alive, need_now, dx, dv, leader_now):
    """Push this frame's percepts (TVs not crashed) and read the ones `delay_frames` frames old.

    A ring buffer of the last delay_frames + 1 percepts per TV, as the TV's deque; before it
    is full the TV sees no merge pressure, the current dx, dv, and the AV not as its leader.
    All arguments and results (N, k).
    """
    n, size, k, _ = s.percepts.shape
    flat = s.percepts.reshape(-1, 4)  # a view: entry (env, slot, tv) at (env * size + slot) * k + tv
    base = _ring_base(n, size, k)  # (env * size) * k + tv
    where = base + (s.percept_count % size) * k
    # each percept's 4 floats as one 32-byte item: `put` and `take` move whole rows, much faster
    # than fancy indexing on a (M, 4) array (the same bytes)
    slots = flat.view(_PERCEPT).reshape(-1)
    percept = np.stack([need_now, dx, dv, leader_now], axis=-1).view(_PERCEPT)[..., 0]
    if alive.all():
        slots.put(where, percept)
    else:
        slots.put(where[alive], percept[alive])
    s.percept_count = s.percept_count + alive
    full = s.percept_count >= s.delay_frames + 1
    old = flat.take(base + ((s.percept_count - s.delay_frames - 1) % size) * k, axis=0)
    return (np.where(full, old[..., 0], 0.0), np.where(full, old[..., 1], dx),
            np.where(full, old[..., 2], dv), full & (old[..., 3] > 0.5))


def fv_tv_act(s, p: tv_model.TVParams, model: TVDriverModel, lanes_count: int,
              lane_end: tuple[float, int] | None = None):
    """The FV's (target_lane, timer), the accelerations (N, 1 + k) of the FV and the k TVs (theirs
    from the TV driver `model`), the TVs' need (N, k).

    `lane_end`: (x, lane) of the obstacle where the AV's start lane ends (None: no end); every
    neighbour search sees it as highway-env's `Road.neighbour_vehicles` sees its objects (after
    the vehicles), a stopped leader of heading 0.

    A crashed vehicle decides nothing (IDMVehicle.act returns at once): its target lane, timer,
    percepts and need stay; its steering and acceleration are overridden by `bicycle_step`.
    """
    n = s.v.shape[0]
    size = s.x.shape[1]
    k = size - TV
    # what the neighbour searches and the IDM of a leader read: the vehicles (and the obstacle)
    near = s if lane_end is None else WithLaneEnd.of(s, *lane_end)
    own_fronts = own_lane_fronts(near.x, near.y, near.lane)[:, :size]
    fv_front = own_fronts[:, FV]
    fv_target, fv_timer = fv_target_lane(s, lanes_count, fv_front, near)
    # IDM of the FV in its lane (and its target lane), of each TV in its lane
    changing = s.lane[:, FV] != fv_target
    target = bool(changing.any())  # the FV's IDM toward its target lane's leader too
    egos = _egos(n, size, target)  # FV, the TVs (, FV again), each over the n envs
    fronts = own_fronts[:, egos[::n][:1 + k]].T.ravel()
    if target:
        fronts = np.concatenate([fronts, neighbours(near.x, near.y, FV, fv_target)[0]])
    m = egos.size // n
    a = idm(near, _tiled_rows(n, m), s.delta[:, egos[::n]].T.ravel(), egos, fronts).reshape(m, n)
    a_fv = np.where(changing, np.minimum(a[0], a[-1]), a[0]) if target else a[0]
    need_now, dx, dv = perceived_now(s, p, own_fronts[:, AV], near)
    alive_tv = ~s.crashed[:, TV:]
    av_leads = own_fronts[:, TV:] == AV
    need, dx, dv, av_led = delayed_percept(s, alive_tv, need_now, dx, dv, av_leads)

    def free_road_idm():
        return idm(s, _tiled_rows(n, k), s.delta[:, TV:].T.ravel(), egos[n:n * (1 + k)],
                   np.full(n * k, -1)).reshape(k, n).T

    a_tv = model.acceleration(TVInputs(
        params=p, a_idm=a[1:1 + k].T, need=need, dx=dx, dv=dv, av_is_leader=av_leads,
        av_was_leader=av_led, speed=s.v[:, TV:], vehicle_length=VEHICLE_LENGTH,
        free_road_idm=free_road_idm))
    acc = clip(np.concatenate([a_fv[:, None], a_tv], axis=1), -dm.ACC_MAX, dm.ACC_MAX)
    return fv_target, fv_timer, acc, np.where(alive_tv, need, s.need)
