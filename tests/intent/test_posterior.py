"""The posterior (eq. 11-14): pyAgrum LazyPropagation against the vectorised numpy one."""

from __future__ import annotations

import numpy as np
import pyagrum as gum
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from socialdrive.features.interaction import FEATURES
from socialdrive.intent.bayesnet import PyAgrumPosterior, to_bayesnet
from socialdrive.intent.discretise import Gaussian
from socialdrive.intent.model import IntentModel, VariableModel, fit_model
from socialdrive.intent.posterior import bin_indices, posterior_yield
from socialdrive.intent.synthetic import synthetic_frames
from tests.intent.strategies import evidence_for, models


@given(models(), st.integers(min_value=0, max_value=2**31 - 1))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_numpy_matches_pyagrum(model: IntentModel, seed: int) -> None:
    ev = evidence_for(model, 25, seed)
    p_np = posterior_yield(model, ev)
    p_ag = PyAgrumPosterior(model).posterior_yield(ev)
    assert p_np.shape == p_ag.shape == (25,)
    np.testing.assert_allclose(p_np, p_ag, rtol=0, atol=1e-9)


def _tiny_model() -> IntentModel:
    """k = 2, edges [0, 1, 2] for every variable, hand-written CPTs."""
    cpts = {"SVO": [[0.8, 0.2], [0.3, 0.7]], "RA": [[0.5, 0.5], [0.5, 0.5]],
            "RV": [[0.6, 0.4], [0.1, 0.9]], "RD": [[0.9, 0.1], [0.4, 0.6]]}
    g = {"passing": Gaussian(0, 1), "yielding": Gaussian(1, 1)}
    variables = {n: VariableModel(n, np.array([0.0, 1.0, 2.0]), g, np.array(c))
                 for n, c in cpts.items()}
    return IntentModel(np.array([0.6, 0.4]), 2, 0.01, 0.99, variables)


def test_hand_computed_posterior() -> None:
    m = _tiny_model()
    ev = {"SVO": [1.5], "RA": [0.2], "RV": [1.2], "RD": [-5.0]}  # bins 1, 0, 1, 0
    joint_y = 0.4 * 0.7 * 0.5 * 0.9 * 0.4
    joint_p = 0.6 * 0.2 * 0.5 * 0.4 * 0.9
    expected = joint_y / (joint_y + joint_p)
    assert posterior_yield(m, ev)[0] == pytest.approx(expected, abs=1e-15)
    assert PyAgrumPosterior(m).posterior_yield(ev)[0] == pytest.approx(expected, abs=1e-15)


def test_missing_evidence_is_marginalised() -> None:
    m = _tiny_model()
    ev = {"SVO": [1.5], "RA": [np.nan], "RV": [np.nan], "RD": [np.nan]}
    expected = 0.4 * 0.7 / (0.4 * 0.7 + 0.6 * 0.2)
    assert posterior_yield(m, ev)[0] == pytest.approx(expected, abs=1e-15)
    assert PyAgrumPosterior(m).posterior_yield(ev)[0] == pytest.approx(expected, abs=1e-15)
    all_missing = {n: [np.nan] for n in FEATURES}
    assert posterior_yield(m, all_missing)[0] == pytest.approx(0.4)


def test_network_structure() -> None:
    bn = to_bayesnet(_tiny_model())
    assert set(bn.names()) == {"I", *FEATURES}
    assert {(bn.variable(a).name(), bn.variable(b).name()) for a, b in bn.arcs()} == {
        ("I", n) for n in FEATURES}
    assert bn.variable("I").labels() == ("passing", "yielding")
    assert bn.variable("SVO").domainSize() == 2


def test_input_forms_agree_and_broadcast() -> None:
    df = synthetic_frames(8, separation=1.0)
    m = fit_model(df, df["label"])
    x = df[list(FEATURES)].to_numpy()
    p_mat = posterior_yield(m, x)
    p_df = posterior_yield(m, df)
    p_dict = posterior_yield(m, {n: df[n].to_numpy() for n in FEATURES})
    np.testing.assert_array_equal(p_mat, p_df)
    np.testing.assert_array_equal(p_mat, p_dict)
    grid = posterior_yield(m, {"SVO": np.linspace(0, 90, 7)[:, None], "RA": 0.0,
                               "RV": np.array([-1.0, 0.0, 1.0]), "RD": 5.0})
    assert grid.shape == (7, 3)
    assert posterior_yield(m, x.reshape(2, -1, 4)).shape == (2, len(df) // 2)


def test_posterior_is_a_probability_at_extremes() -> None:
    df = synthetic_frames(8, separation=4.0)
    m = fit_model(df, df["label"])
    # SVO at the ends of its range [0, 90], the others at the ends of the float range
    ev = np.array([[90.0, 1e300, 1e300, 1e300], [0.0, -1e300, -1e300, -1e300]])
    p = posterior_yield(m, ev)
    assert np.all((p >= 0) & (p <= 1)) and np.isfinite(p).all()
    assert p[0] > 0.99 and p[1] < 0.01  # yielding is the high side of every synthetic feature


def test_bad_evidence() -> None:
    m = _tiny_model()
    with pytest.raises(ValueError, match="missing variable"):
        posterior_yield(m, {"SVO": [1.0]})
    with pytest.raises(ValueError, match="last axis"):
        posterior_yield(m, np.zeros((3, 5)))
    with pytest.raises(ValueError, match="broadcast"):
        posterior_yield(m, {"SVO": np.zeros(3), "RA": np.zeros(4), "RV": 0.0, "RD": 0.0})


def test_bins_reported() -> None:
    m = _tiny_model()
    b = bin_indices(m, np.array([[1.5, 0.2, np.nan, 9.0]]))
    np.testing.assert_array_equal(b, [[1, 0, -1, 1]])


def test_pyagrum_engine_is_lazy_propagation() -> None:
    engine = PyAgrumPosterior(_tiny_model())
    assert isinstance(engine.engine, gum.LazyPropagation)
