"""The TV model's pure functions against hand-worked values and kinematics.

Both backends call these same functions, so step parity cannot see a bug in them: these tests
carry the weight (docs/tv-models.md).  The parameters differ from the defaults
(e.g. anticipation 0.3, not 1) so that every term matters.
"""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.sim import tv_model
from socialdrive.sim.tv_model import TVParams


def _params(**over) -> TVParams:
    base = dict(intention="yielding", svo_deg=45.0, reaction_time=0.5, other_weight=2.0,
                engage_ahead=15.0, max_yield_decel=6.0, yield_gap=10.0, yield_horizon=2.0,
                anticipation=0.3, constrained_headway=3.0, signal_offset=0.25,
                signal_lateral_speed=0.25)
    return TVParams(**{**base, **over})


def test_merge_pressure_truth_table():
    p = _params()
    cases = [  # offset toward the TV's lane, lateral speed toward it, constrained, in TV lane -> need
        (0.30, 0.00, False, False, 1.0),  # offset signal
        (0.25, 0.00, False, False, 1.0),  # at the threshold
        (0.00, 0.30, False, False, 1.0),  # lateral speed signal alone
        (0.00, 0.25, False, False, 1.0),
        (0.24, 0.24, True, False, 0.3),  # no signal, stuck behind a slow leader: anticipation
        (0.24, 0.24, False, False, 0.0),
        (-1.0, -1.0, True, False, 0.3),  # moving away: no signal
        (0.30, 0.30, True, True, 0.0),  # already in the TV's lane
        (0.00, 0.00, True, True, 0.0),
    ]
    off, vel, con, inl, want = (np.array(c) for c in zip(*cases, strict=True))
    np.testing.assert_array_equal(tv_model.merge_pressure(off, vel, con, inl, p), want)


def test_is_constrained_truth_table():
    p = _params()
    cases = [  # gap to leader, AV speed, leader speed, has leader -> constrained
        (50.0, 20.0, 20.0, True, True),  # 2.5 s < 3 s
        (70.0, 20.0, 20.0, True, False),  # 3.5 s
        (59.9, 20.0, 21.0, True, True),  # leader at most 1 m/s faster
        (50.0, 20.0, 21.5, True, False),  # leader pulling away
        (50.0, 20.0, 10.0, False, False),  # no leader
        (2.0, 0.5, 0.0, True, True),  # a crawling AV: time gap over max(v, 1) = 2 s
        (3.5, 0.5, 0.0, True, False),  # 3.5 s
    ]
    gap, v, lead, has, want = (np.array(c) for c in zip(*cases, strict=True))
    np.testing.assert_array_equal(tv_model.is_constrained(gap, v, lead, has, p), want)


def test_gap_opening_acceleration_by_hand_and_by_kinematics():
    kw = dict(vehicle_length=5.0, yield_gap=10.0, horizon=2.0, max_decel=6.0)
    # dx = 20, dv = -5: 2 (20 - 5 - 10 - 5 * 2) / 2^2 = -2.5
    assert tv_model.gap_opening_acceleration(20.0, -5.0, **kw) == pytest.approx(-2.5)
    assert tv_model.gap_opening_acceleration(0.0, -5.0, **kw) == -6.0  # would need -12.5
    rng = np.random.default_rng(0)
    dx, dv = rng.uniform(-10, 60, 500), rng.uniform(-15, 5, 500)
    a = tv_model.gap_opening_acceleration(dx, dv, **kw)
    free = a > -6.0
    assert free.sum() > 100 and (~free).sum() > 100
    # the AV keeps its speed, the TV accelerates at a for T s: the bumper gap is then yield_gap
    t = kw["horizon"]
    gap_after = dx[free] + dv[free] * t - 0.5 * a[free] * t**2 - kw["vehicle_length"]
    np.testing.assert_allclose(gap_after, kw["yield_gap"], atol=1e-9)
    need = 2 * (dx[~free] + dv[~free] * t - 15.0) / t**2
    assert (need < -6.0).all()  # clipped only where more braking than max_decel was needed


def test_svo_acceleration_by_hand():
    assert tv_model.svo_acceleration(45.0, 1.0, -2.0, other_weight=2.0) == pytest.approx(-1.0)
    assert tv_model.svo_acceleration(0.0, 1.0, -2.0, other_weight=2.0) == pytest.approx(1.0)
    assert tv_model.svo_acceleration(90.0, 1.0, -2.0, other_weight=2.0) == pytest.approx(-2.0)
    # phi = 30 deg, kappa = 0.5: (cos 30 * 3 + 0.5 sin 30 * 0) / (cos 30 + 0.25)
    c = np.cos(np.pi / 6)
    assert tv_model.svo_acceleration(30.0, 3.0, 0.0, other_weight=0.5) == pytest.approx(3 * c / (c + 0.25))


@pytest.mark.parametrize("a_idm, need, dx, dv, want", [
    (1.0, 1.0, 20.0, -5.0, (1.0 + 2 * -2.5) / 3),  # a_other = min(a_gap = -2.5, a_idm)
    (1.0, 0.5, 20.0, -5.0, (1.0 + 2 * (0.5 * -2.5 + 0.5 * 1.0)) / 3),  # half the need
    (1.0, 0.0, 20.0, -5.0, 1.0),  # no need: IDM
    (-3.0, 1.0, 20.0, -5.0, -3.0),  # IDM already brakes harder than the gap needs
    (1.0, 1.0, -15.0, -5.0, (1.0 + 2 * -6.0) / 3),  # 15 m ahead: still engaged, a_gap clipped
    (1.0, 1.0, -15.5, -5.0, 1.0),  # further ahead: disengaged
])
def test_tv_acceleration_by_hand(a_idm, need, dx, dv, want):
    p = _params()  # phi = 45 deg, kappa = 2: a = (a_idm + 2 a_other) / 3
    assert tv_model.tv_acceleration(p, a_idm, need, dx, dv, 5.0) == pytest.approx(want, abs=1e-12)


def test_passer_braking_bound_hand_worked():
    """-4.5 bounded at 2 -> -2 for a passer; a yielder keeps -4.5; no bound: unchanged."""
    a = np.array([-4.5, -4.5, -1.0, 1.5, -2.0])
    who = np.array(["passing", "yielding", "passing", "passing", "passing"], dtype=object)
    np.testing.assert_array_equal(tv_model.passer_braking_bound(a, who, 2.0),
                                  [-2.0, -4.5, -1.0, 1.5, -2.0])
    np.testing.assert_array_equal(tv_model.passer_braking_bound(a, who, None), a)
    assert float(tv_model.passer_braking_bound(-6.0, "passing", 2.5)) == -2.5  # one TV (scalars)
    assert float(tv_model.passer_braking_bound(-6.0, "yielding", 2.5)) == -6.0


def test_tv_acceleration_bounds_only_passers():
    """The AV cut in close ahead: IDM brakes hard; the bound holds the passer at -2 only."""
    a_idm, need, dx, dv = np.array([-5.0]), 0.0, 8.0, -10.0  # AV in the lane: need 0, a* = a_idm
    for who, want in (("passing", -2.0), ("yielding", -5.0)):
        p = _params(intention=who, svo_deg=0.0, passer_max_decel=2.0)
        assert float(tv_model.tv_acceleration(p, a_idm, need, dx, dv, 5.0)[0]) == want
    p = _params(intention="passing", svo_deg=0.0)  # default: no bound
    assert float(tv_model.tv_acceleration(p, a_idm, need, dx, dv, 5.0)[0]) == -5.0


def test_passer_bound_read_from_config():
    from socialdrive.sim.config import make_config
    p = TVParams.from_config(make_config({"tv_passer_max_decel": 2.0}), "passing", 5.0, 0.5)
    assert p.passer_max_decel == 2.0
    assert TVParams.from_config(make_config(), "passing", 5.0, 0.5).passer_max_decel is None


def test_passer_idm_hand_worked():
    """Free-road IDM only where a passer has the AV as leader now but not `reaction_time` ago."""
    a_idm, a_free = np.array([-4.0, -4.0, -4.0, -4.0, -1.0]), np.array([0.5, 0.5, 0.5, 0.5, 0.5])
    now = np.array([True, True, True, False, True])
    then = np.array([False, True, False, False, False])
    who = np.array(["passing", "passing", "yielding", "passing", "passing"], dtype=object)
    np.testing.assert_array_equal(tv_model.passer_idm(a_idm, a_free, now, then, who, True),
                                  [0.5, -4.0, -4.0, -4.0, 0.5])
    np.testing.assert_array_equal(tv_model.passer_idm(a_idm, a_free, now, then, who, False), a_idm)
    assert float(tv_model.passer_idm(-3.0, 0.2, True, False, "passing", True)) == 0.2  # scalars
