"""RES (`socialdrive.features.residual`): worked by hand, and the IDM against the simulator's."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from socialdrive.features.residual import (
    IDM_AUTHORITY,
    idm_default,
    lane_leader,
    residual_acceleration,
)
from socialdrive.sim import driver_models as dm
from socialdrive.sim.interactions import case_from_log


def test_res_by_hand() -> None:
    # leader 100 m ahead, 30 vs 25 m/s, at the desired speed (free term 0):
    # d* = 10 + 1.5 * 30 + 30 * 5 / (2 sqrt(3 * 5)) = 74.3649; a_IDM = -3 (d*/100)^2 = -1.65904
    assert residual_acceleration(30.0, -3.0, 30.0, True, 100.0, 25.0) == pytest.approx(
        -3.0 + 1.659042, abs=1e-5)
    # free road, 28 m/s wanting 30: a_IDM = 3 (1 - (28/30)^4) = 3 (1 - 0.7588346) = 0.7234963
    assert residual_acceleration(28.0, -1.0, 30.0, False, np.nan, np.nan) == pytest.approx(
        -1.0 - 0.7234963, abs=1e-6)
    # a cut-in 10 m ahead: IDM asks far more than the authority; a TV braking at 3 m/s^2 has
    # RES = -3 - (-6) = +3 (it brakes less than its car-following asks: an assertive passer)
    assert residual_acceleration(30.0, -3.0, 30.0, True, 10.0, 20.0) == pytest.approx(3.0)
    # NaN leader state (NGSIM: the preceding vehicle is not in the file): NaN
    assert np.isnan(residual_acceleration(30.0, -3.0, 30.0, True, np.nan, np.nan))
    assert np.isnan(residual_acceleration(30.0, -3.0, 30.0, True, np.nan, 25.0))
    assert not np.isnan(residual_acceleration(30.0, -3.0, 30.0, False, np.nan, np.nan))


def test_idm_is_the_simulators_on_a_straight_road() -> None:
    rng = np.random.default_rng(0)
    n = 500
    v, v0, lead_v = rng.uniform(0, 45, n), rng.uniform(20, 45, n), rng.uniform(0, 45, n)
    gap, has = rng.uniform(3, 150, n), rng.random(n) < 0.7
    ref = dm.idm_acceleration(v, v0, 4.0, has_front=has, gap=gap, front_speed=lead_v)
    np.testing.assert_allclose(idm_default(v, v0, has, gap, lead_v),
                               np.clip(ref, -IDM_AUTHORITY, IDM_AUTHORITY), rtol=1e-12)
    assert (dm.COMFORT_ACC_MAX, -dm.COMFORT_ACC_MIN, dm.DISTANCE_WANTED, dm.TIME_WANTED,
            dm.DELTA, dm.ACC_MAX) == (3.0, 5.0, 10.0, 1.5, 4.0, IDM_AUTHORITY)


def test_lane_leader_is_the_nearest_ahead_in_the_lane() -> None:
    x, lane = np.array([0.0, 0.0, 0.0]), np.array([1, 1, 1])
    ox = np.array([[30.0, 10.0], [30.0, 10.0], [-5.0, 50.0]])
    ov = np.array([[20.0, 25.0], [20.0, 25.0], [20.0, 25.0]])
    ol = np.array([[1, 1], [1, 0], [1, 0]])
    has, gap, v = lane_leader(x, lane, ox, ov, ol)
    assert has.tolist() == [True, True, False]
    np.testing.assert_array_equal(gap[:2], [10.0, 30.0])
    np.testing.assert_array_equal(v[:2], [25.0, 20.0])
    assert np.isnan(gap[2]) and np.isnan(v[2])


def test_case_from_log_writes_res_by_hand() -> None:
    """Three frames: the AV changes into the TV's lane 89 m ahead at frame 1; the FV stays in
    the AV's old lane.  The TV's desired speed is its first-frame speed, 30 m/s."""
    log = pd.DataFrame({
        "av_x": [90.0, 92.0, 94.0], "av_speed": [25.0, 25.0, 25.0], "av_acc": [0.0] * 3,
        "av_lane": [0, 1, 1],
        "fv_x": [130.0, 132.0, 134.0], "fv_speed": [20.0] * 3, "fv_lane": [0, 0, 0],
        "tv_x": [0.0, 3.0, 6.0], "tv_speed": [30.0, 30.0, 28.0], "tv_acc": [-1.0, -2.0, -3.0],
        "tv_lane": [1, 1, 1]})
    rows, _ = case_from_log(log, 0, "yielding", half=30, feature_set="paper+res")
    # frame 0: free road at the desired speed, a_IDM = 0
    # frame 1: d* = 10 + 1.5 * 30 + 30 * 5 / (2 sqrt 15) = 74.3649; a_IDM = -3 (d*/89)^2
    #          = -2.09448
    # frame 2: free 3 (1 - (28/30)^4) = 0.72350; d* = 10 + 42 + 28 * 3 / (2 sqrt 15)
    #          = 62.8444; a_IDM = 0.72350 - 3 (d*/88)^2 = -0.80649
    np.testing.assert_allclose(rows["RES"], [-1.0, -2.0 + 2.09448, -3.0 + 0.80649], atol=1e-5)
    paper, _ = case_from_log(log, 0, "yielding", half=30)
    assert "RES" not in paper.columns
    with pytest.raises(ValueError, match="unknown feature set"):
        case_from_log(log, 0, "yielding", feature_set="nope")
