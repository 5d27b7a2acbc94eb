"""SVO angle edge cases and the signs of the interaction features."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from socialdrive.features.interaction import interaction_features, step_features
from socialdrive.features.svo import SVO_BOTH_STILL_DEG, svo_angle

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


def test_svo_regular_values() -> None:
    np.testing.assert_allclose(svo_angle(1.0, 1.0), 45.0)
    np.testing.assert_allclose(svo_angle(1.0, 0.0), 0.0)
    np.testing.assert_allclose(svo_angle(np.sqrt(3.0), 1.0), 30.0)
    np.testing.assert_allclose(svo_angle(1.0, np.sqrt(3.0)), 60.0)


def test_svo_tv_still_is_altruistic_90() -> None:
    assert float(svo_angle(0.0, 2.0)) == 90.0


def test_svo_both_still_is_45() -> None:
    assert float(svo_angle(0.0, 0.0)) == SVO_BOTH_STILL_DEG == 45.0


def test_svo_negative_zero_is_not_180() -> None:
    assert float(svo_angle(-0.0, -0.0)) == 45.0
    assert float(svo_angle(-0.0, 1.0)) == 90.0
    assert float(svo_angle(1.0, -0.0)) == 0.0


def test_svo_reversing_is_clipped() -> None:
    # TV reverses, AV moves: TV gains nothing -> 90 deg
    assert float(svo_angle(-1.0, 1.0)) == 90.0
    # AV reverses, TV moves: AV gains nothing -> 0 deg
    assert float(svo_angle(1.0, -1.0)) == 0.0
    # both reverse: as both still
    assert float(svo_angle(-1.0, -3.0)) == 45.0


def test_svo_elementwise_and_no_warning() -> None:
    d_self = np.array([0.0, 0.0, -1.0, 1.0, 2.0])
    d_other = np.array([0.0, 1.0, 0.0, 1.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        phi = svo_angle(d_self, d_other)
    np.testing.assert_allclose(phi, [45.0, 90.0, 45.0, 45.0, 0.0])
    assert phi.shape == (5,)


@given(finite, finite)
def test_svo_always_in_range(d_self: float, d_other: float) -> None:
    phi = float(svo_angle(d_self, d_other))
    assert 0.0 <= phi <= 90.0


@given(st.floats(min_value=1e-3, max_value=1e3), st.floats(min_value=1e-3, max_value=1e3))
def test_svo_monotone_in_other_gain(d_self: float, d_other: float) -> None:
    assert float(svo_angle(d_self, 2 * d_other)) >= float(svo_angle(d_self, d_other))


def _traj() -> dict[str, np.ndarray]:
    t = np.arange(5) * 0.1
    return {
        "av_x": 100.0 + 10.0 * t, "av_v": np.full(5, 10.0), "av_a": np.full(5, 0.5),
        "tv_x": 90.0 + 20.0 * t, "tv_v": np.full(5, 20.0), "tv_a": np.full(5, -1.0),
    }


def test_interaction_feature_signs_av_minus_tv() -> None:
    f = interaction_features(**_traj())
    assert set(f) == {"SVO", "RA", "RV", "RD"}
    np.testing.assert_allclose(f["RD"], 10.0 - 1.0 * np.arange(5))  # AV ahead, gap closing
    np.testing.assert_allclose(f["RV"], -10.0)  # AV slower
    np.testing.assert_allclose(f["RA"], 1.5)
    # TV moves 2 m, AV 1 m per frame: atan(1/2)
    np.testing.assert_allclose(f["SVO"], np.degrees(np.arctan(0.5)))


def test_first_frame_uses_forward_difference() -> None:
    tr = _traj()
    tr["tv_x"] = np.array([0.0, 1.0, 1.0, 3.0, 4.0])  # TV stands still in frame 2
    tr["av_x"] = np.array([0.0, 1.0, 2.0, 3.0, 3.0])
    f = interaction_features(**tr)
    np.testing.assert_allclose(f["SVO"], [45.0, 45.0, 90.0, np.degrees(np.arctan(0.5)), 0.0])


def test_single_frame_and_empty() -> None:
    one = {k: v[:1] for k, v in _traj().items()}
    f = interaction_features(**one)
    assert f["SVO"].tolist() == [45.0]
    empty = {k: v[:0] for k, v in _traj().items()}
    assert all(v.shape == (0,) for v in interaction_features(**empty).values())


def test_interaction_features_bad_input() -> None:
    tr = _traj()
    tr["tv_v"] = tr["tv_v"][:3]
    with pytest.raises(ValueError, match="length"):
        interaction_features(**tr)
    tr = _traj()
    tr["av_x"] = tr["av_x"].reshape(1, 5)
    with pytest.raises(ValueError, match="1-D"):
        interaction_features(**tr)


def test_step_features_matches_trajectory_form() -> None:
    rng = np.random.default_rng(0)
    tr = {k: v + rng.normal(size=5) for k, v in _traj().items()}
    f = interaction_features(**tr)
    s = step_features(tr["av_x"][:-1], tr["av_x"][1:], tr["tv_x"][:-1], tr["tv_x"][1:],
                      tr["av_v"][1:], tr["tv_v"][1:], tr["av_a"][1:], tr["tv_a"][1:])
    for k in f:
        np.testing.assert_allclose(s[k], f[k][1:])


def test_step_features_broadcasts() -> None:
    s = step_features(np.zeros((3, 1)), np.ones((3, 1)), 0.0, np.arange(4.0), 1.0, 2.0, 0.0, 0.0)
    assert all(v.shape == (3, 4) for v in s.values())
    np.testing.assert_allclose(s["RD"][0], 1.0 - np.arange(4.0))
    assert s["SVO"][0, 0] == 90.0  # TV did not move


def test_step_features_not_broadcastable() -> None:
    with pytest.raises(ValueError, match="broadcast"):
        step_features(np.zeros(3), np.zeros(4), 0, 0, 0, 0, 0, 0)
