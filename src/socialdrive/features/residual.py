"""RES: the TV's acceleration beyond what its own car-following explains (documented extension).

The paper's evidence (SVO, RA, RV, RD) describes the AV-TV pair only.  A yielder reveals
itself by braking *without a reason of its own*: no slower leader in its lane asks for it.
RES measures exactly that,

    RES = tv_a - a_IDM(tv_v, v0, leader gap, leader speed)          (m/s^2)

with ``a_IDM`` the Intelligent Driver Model with highway-env's default parameters
(:data:`IDM_DEFAULTS`: a = 3 m/s^2, b = 5 m/s^2, d0 = 10 m centre to centre, T = 1.5 s,
delta = 4; clipped at +-6 m/s^2, the vehicle's authority) toward the TV's **own leader**: the nearest vehicle ahead of it in its lane
(:func:`lane_leader`; once the AV is in the TV's lane and ahead of it, the AV), free road if
there is none.  The desired speed ``v0`` is not observable; the TV's speed at the case's first
frame stands for it (3 s before the lane change a driver cruises at what it wants).  RES < 0:
the TV brakes harder than its car-following needs (it opens a gap: yielding); RES ~ 0: it drives
its own car-following; RES > 0: it brakes less than a close leader asks for (an assertive
passer's bounded braking).

Why here, not in ``socialdrive.sim``: the features layer is the one both the simulator's
recorders and the NGSIM pipeline may import (ngsim and intent may not import sim), and this
IDM is a pure formula on arrays, no vehicle dynamics.  It is the formula of
:func:`socialdrive.sim.driver_models.idm_acceleration` on a straight road (headings 0, the same
constants); tests/features/test_residual.py checks the two against each other, so they cannot
drift apart silently.

Missing: a frame whose leader is known to exist but whose position or speed is not (an NGSIM
``Preceding`` absent from the file) gets RES = NaN; the intention model treats NaN evidence as
not observed (the node is marginalised out, :mod:`socialdrive.intent.posterior`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from socialdrive.features.evidence import EvidenceFeature, Series, State

#: The feature's name (a column of the frames table, an evidence node of the network).
RES = "RES"
#: highway-env IDMVehicle's constants (m/s^2, m/s^2, m centre to centre, s, exponent).
IDM_DEFAULTS: dict[str, float] = {"acc_max": 3.0, "comfort_decel": 5.0, "distance_wanted": 10.0,
                                  "time_wanted": 1.5, "delta": 4.0}
#: |a_IDM| is clipped here (m/s^2): a vehicle's authority, as highway-env's IDMVehicle.act clips
#: its IDM wish (ACC_MAX); unclipped, a cut-in at a few metres asks for -90 m/s^2.
IDM_AUTHORITY = 6.0
_NOT_ZERO = 1e-2  # highway_env.utils.not_zero


def _not_zero(x: np.ndarray) -> np.ndarray:
    return np.where(np.abs(x) > _NOT_ZERO, x, np.where(x >= 0, _NOT_ZERO, -_NOT_ZERO))


def idm_default(v: ArrayLike, target_speed: ArrayLike, has_leader: ArrayLike,
                gap: ArrayLike, leader_v: ArrayLike) -> np.ndarray:
    """IDM acceleration (m/s^2) with :data:`IDM_DEFAULTS`, clipped at +-:data:`IDM_AUTHORITY`,
    broadcasting.

    ``gap``: leader x minus ego x (centre to centre, or front to front: the same for equal
    lengths); ignored where ``has_leader`` is False (free road)."""
    p = IDM_DEFAULTS
    v = np.asarray(v, dtype=np.float64)
    v0 = _not_zero(np.asarray(target_speed, dtype=np.float64))
    free = p["acc_max"] * (1 - np.power(np.maximum(v, 0) / np.abs(v0), p["delta"]))
    has = np.asarray(has_leader, dtype=bool)
    d_star = (p["distance_wanted"] + v * p["time_wanted"]
              + v * (v - np.asarray(leader_v, dtype=np.float64))
              / (2 * np.sqrt(p["acc_max"] * p["comfort_decel"])))
    g = _not_zero(np.where(has, np.asarray(gap, dtype=np.float64), 1.0))
    a = np.where(has, free - p["acc_max"] * (d_star / g) ** 2, free)
    unknown = has & (np.isnan(np.asarray(gap, dtype=np.float64)) | np.isnan(d_star))
    return np.where(unknown, np.nan, np.clip(a, -IDM_AUTHORITY, IDM_AUTHORITY))


def residual_acceleration(tv_v: ArrayLike, tv_a: ArrayLike, target_speed: ArrayLike,
                          has_leader: ArrayLike, gap: ArrayLike,
                          leader_v: ArrayLike) -> np.ndarray:
    """RES = tv_a - :func:`idm_default` (NaN in, NaN out: a missing leader state)."""
    return np.asarray(tv_a, dtype=np.float64) - idm_default(tv_v, target_speed, has_leader,
                                                            gap, leader_v)


def lane_leader(x: ArrayLike, lane: ArrayLike, others_x: ArrayLike, others_v: ArrayLike,
                others_lane: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nearest vehicle strictly ahead in the same lane, per frame.

    Args:
        x, lane: the ego's position and lane index, shape (T,).
        others_x, others_v, others_lane: the other vehicles', shape (T, M).

    Returns:
        (has_leader (T,) bool, gap (T,) m, leader speed (T,) m/s); gap and speed NaN where
        there is no leader.
    """
    x = np.asarray(x, dtype=np.float64)
    ox = np.asarray(others_x, dtype=np.float64)
    d = ox - x[:, None]
    ahead = (np.asarray(others_lane) == np.asarray(lane)[:, None]) & (d > 0)
    d_masked = np.where(ahead, d, np.inf)
    j = np.argmin(d_masked, axis=1)
    has = ahead.any(axis=1)
    rows = np.arange(x.shape[0])
    gap = np.where(has, d_masked[rows, j], np.nan)
    speed = np.where(has, np.asarray(others_v, dtype=np.float64)[rows, j], np.nan)
    return has, gap, speed


def _res_trajectory(r: Series) -> np.ndarray:
    """Over a recording: the desired speed is the TV's speed at the recording's first frame."""
    tv_v = r["tv_v"]
    return residual_acceleration(tv_v, r["tv_a"], tv_v[0], r["tv_has_leader"] > 0.5,
                                 r["tv_leader_gap"], r["tv_leader_v"])


def _res_step(s: State) -> np.ndarray:
    """Online: the TV's current speed and acceleration against the IDM toward its current lane
    leader, its speed at the episode's first frame (``tv_v0``) standing for the desired speed."""
    return residual_acceleration(s["tv_v"], s["tv_a"], s["tv_v0"], s["tv_has_leader"] > 0.5,
                                 s["tv_leader_gap"], s["tv_leader_v"])


#: RES as an evidence feature (its feature set: ``paper+res``).
RES_FEATURE = EvidenceFeature(
    RES, (-np.inf, np.inf), "m/s^2", "the TV's deceleration beyond its own car-following",
    ("tv_v", "tv_a", "tv_has_leader", "tv_leader_gap", "tv_leader_v", "tv_v0"),
    _res_trajectory, _res_step)
