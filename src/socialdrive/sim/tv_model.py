"""The target vehicle's decision as pure functions (scalars or numpy arrays alike).

The TV chooses its longitudinal acceleration by maximising the SVO utility of the
paper's eq. (1),

    U(a) = cos(phi) * U_self(a) + sin(phi) * U_other(a),

with quadratic utilities around what each party prefers:

    U_self(a)  = -(a - a_self)^2           a_self: the TV's IDM acceleration (its own goal, safe
                                            toward its own leader)
    U_other(a) = -kappa * (a - a_other)^2  a_other: what the AV needs from it, min(a_self, a_gap),
                                            a_gap opening `yield_gap` metres behind the AV within
                                            `horizon` seconds, weighted by the AV's merge pressure

whose maximiser is the weighted mean

    a* = (cos(phi) a_self + kappa sin(phi) a_other) / (cos(phi) + kappa sin(phi)).

A prosocial TV (large phi) follows a_other and opens a gap; an individualistic TV
(phi near 0) follows a_self and keeps its speed.  Since a_other <= a_self, a* never exceeds
the IDM acceleration: both keep IDM's safety toward their own leader.

An assertive passer (`passer_max_decel`, config key ``tv_passer_max_decel``): a passing TV
brakes at most at that deceleration, whatever its IDM asks for (`passer_braking_bound`); a
yielding TV keeps IDM's full authority.  None (the default): no bound beyond today's.  With
``tv_passer_delayed_leader`` a passing TV takes the AV in its lane as its IDM leader only once it
perceived it there `reaction_time` ago (`passer_idm`); before, it drives on free-road IDM.
These are the kernels of the ``svo`` TV driver model (`socialdrive.sim.tv_models.svo`, the
default of the config key ``tv_model``).  See docs/tv-models.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from socialdrive.sim.constants import PASSING

Scalar = float | np.ndarray  # a float for one TV, an array for a batch of them


@dataclass(frozen=True)
class TVParams:
    """One TV's driver parameters; each field a float, or an array for a batch of TVs.

    The behaviour fields are the config keys ``tv_<field>`` (see `socialdrive.sim.config`).
    """

    intention: Any
    svo_deg: Scalar
    reaction_time: Scalar
    other_weight: Scalar
    engage_ahead: Scalar
    max_yield_decel: Scalar
    yield_gap: Scalar
    yield_horizon: Scalar
    anticipation: Scalar
    constrained_headway: Scalar
    signal_offset: Scalar
    signal_lateral_speed: Scalar
    passer_max_decel: float | None = None  # m/s^2; None: a passing TV brakes as IDM asks
    passer_delayed_leader: bool = False  # True: a passing TV follows the AV only reaction_time late
    max_decel: float | None = None  # m/s^2, every TV's braking bound; None: as its model asks

    @classmethod
    def from_config(cls, config: Mapping[str, Any], intention: Any, svo_deg: Scalar,
                    reaction_time: Scalar) -> TVParams:
        """The sampled quantities given, the behaviour fields read from the ``tv_*`` keys."""
        sampled = {"intention": intention, "svo_deg": svo_deg, "reaction_time": reaction_time}
        rest = {f.name: config[f"tv_{f.name}"] for f in fields(cls) if f.name not in sampled}
        return cls(**sampled, **rest)


def merge_pressure(
    lateral_offset_toward: np.ndarray | float,
    lateral_speed_toward: np.ndarray | float,
    constrained: np.ndarray | bool,
    in_tv_lane: np.ndarray | bool,
    p: TVParams,
) -> np.ndarray:
    """How strongly the TV perceives the AV's wish to enter its lane, in [0, 1].

    1 when the AV signals by moving toward the TV's lane (offset or lateral speed above the
    thresholds); `anticipation` when it is merely stuck behind a slower leader; 0 otherwise,
    and 0 once the AV is in the TV's lane (then the TV's IDM treats it as its leader).
    """
    signal = (np.asarray(lateral_offset_toward) >= p.signal_offset) | (
        np.asarray(lateral_speed_toward) >= p.signal_lateral_speed
    )
    need = np.where(signal, 1.0, np.where(constrained, p.anticipation, 0.0))
    return np.where(in_tv_lane, 0.0, need)


def is_constrained(
    gap_to_leader: np.ndarray | float,
    av_speed: np.ndarray | float,
    leader_speed: np.ndarray | float,
    has_leader: np.ndarray | bool,
    p: TVParams,
) -> np.ndarray:
    """The AV is stuck: a leader in its lane no faster than it, within `p.constrained_headway` s."""
    gap = np.asarray(gap_to_leader, dtype=float)
    time_gap = gap / np.maximum(np.asarray(av_speed, dtype=float), 1.0)
    return np.asarray(has_leader) & (time_gap < p.constrained_headway) & (
        np.asarray(leader_speed) <= np.asarray(av_speed) + 1.0
    )


def gap_opening_acceleration(
    dx: np.ndarray | float,
    dv: np.ndarray | float,
    *,
    vehicle_length: float,
    yield_gap: float,
    horizon: float,
    max_decel: float,
) -> np.ndarray:
    """Constant acceleration that puts the TV `yield_gap` metres (bumper to bumper) behind the AV
    after `horizon` seconds, the AV keeping its speed.

    dx = x_AV - x_TV (centres, m), dv = v_AV - v_TV (m/s).  Clipped below at -max_decel.
    """
    a = 2.0 * (np.asarray(dx) - vehicle_length - yield_gap + np.asarray(dv) * horizon) / horizon**2
    return np.maximum(a, -max_decel)


def svo_acceleration(
    phi_deg: np.ndarray | float,
    a_self: np.ndarray | float,
    a_other: np.ndarray | float,
    *,
    other_weight: float,
) -> np.ndarray:
    """argmax_a cos(phi) U_self(a) + sin(phi) U_other(a) for the quadratic utilities above."""
    phi = np.deg2rad(phi_deg)
    c, s = np.cos(phi), other_weight * np.sin(phi)
    return (c * np.asarray(a_self) + s * np.asarray(a_other)) / (c + s)


def tv_acceleration(
    p: TVParams,
    a_idm: np.ndarray | float,
    need: np.ndarray | float,
    dx: np.ndarray | float,
    dv: np.ndarray | float,
    vehicle_length: float,
) -> np.ndarray:
    """The TV's acceleration: the SVO-weighted compromise between its IDM wish and the AV's need.

    Engaged only while the TV has not gone well past the AV (its centre at most
    `p.engage_ahead` metres ahead of the AV's: dx >= -engage_ahead); past that the AV would merge behind it and
    needs nothing from it.
    """
    a_idm = np.asarray(a_idm, dtype=float)
    a_gap = gap_opening_acceleration(
        dx, dv, vehicle_length=vehicle_length, yield_gap=p.yield_gap, horizon=p.yield_horizon,
        max_decel=p.max_yield_decel,
    )
    engaged = np.asarray(dx) >= -p.engage_ahead
    need = np.where(engaged, np.asarray(need, dtype=float), 0.0)
    a_other = need * np.minimum(a_gap, a_idm) + (1.0 - need) * a_idm
    a = svo_acceleration(p.svo_deg, a_idm, a_other, other_weight=p.other_weight)
    a = passer_braking_bound(a, p.intention, p.passer_max_decel)
    return a if p.max_decel is None else np.maximum(a, -float(p.max_decel))


def passer_braking_bound(
    a: np.ndarray | float,
    intention: Any,
    max_decel: float | None,
) -> np.ndarray:
    """`a`, bounded below at -max_decel where the TV is passing; yielding TVs unchanged.

    `intention`: a string or an array of them (``"yielding"`` / ``"passing"``); `max_decel`
    None: no bound (today's behaviour, `a` returned as a float array).
    """
    a = np.asarray(a, dtype=float)
    if max_decel is None:
        return a
    return np.where(np.asarray(intention) == PASSING, np.maximum(a, -float(max_decel)), a)



def passer_idm(
    a_idm: np.ndarray | float,
    a_free: np.ndarray | float,
    av_is_leader: np.ndarray | bool,
    av_was_leader: np.ndarray | bool,
    intention: Any,
    delayed: bool,
) -> np.ndarray:
    """The TV's IDM wish with a reaction delay toward a cutting-in AV, for passing TVs.

    a_idm: IDM toward the TV's current leader; a_free: free-road IDM.  Where the AV is the
    leader now (`av_is_leader`) but was not as perceived `reaction_time` ago (`av_was_leader`),
    a passing TV has not yet reacted to it: free-road IDM.  `delayed` False, or a yielding TV:
    `a_idm` unchanged.
    """
    a_idm = np.asarray(a_idm, dtype=float)
    if not delayed:
        return a_idm
    unseen = (np.asarray(av_is_leader) & ~np.asarray(av_was_leader, dtype=bool)
              & (np.asarray(intention) == PASSING))
    return np.where(unseen, np.asarray(a_free, dtype=float), a_idm)
