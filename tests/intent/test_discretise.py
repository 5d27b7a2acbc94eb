"""Discretisation of the class Gaussians (eq. 5-10) and the bin lookup."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from socialdrive.intent.discretise import (
    MASS_FLOOR,
    Gaussian,
    bin_index,
    bin_masses,
    equal_width_edges,
    fit_gaussian,
    support_bounds,
)
from socialdrive.intent.model import discretise_variable, fit_model
from socialdrive.intent.synthetic import synthetic_frames
from tests.intent.strategies import gaussians


@given(gaussians, gaussians, st.integers(min_value=1, max_value=30))
@settings(max_examples=200)
def test_cpt_rows_sum_to_one_and_edges_increase(g0: Gaussian, g1: Gaussian, k: int) -> None:
    var = discretise_variable("X", {"passing": g0, "yielding": g1}, k, 0.01, 0.99)
    assert var.edges.shape == (k + 1,)
    assert np.all(np.diff(var.edges) > 0)
    assert var.cpt.shape == (2, k)
    np.testing.assert_allclose(var.cpt.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(var.cpt > 0)


def test_support_is_lowest_p1_and_highest_p2_ppf() -> None:
    g0, g1 = Gaussian(0.0, 1.0), Gaussian(10.0, 3.0)
    lo, hi = support_bounds([g0, g1], 0.01, 0.99)
    assert lo == pytest.approx(norm.ppf(0.01, 0, 1))
    assert hi == pytest.approx(norm.ppf(0.99, 10, 3))
    # the other class's bounds are inside
    assert lo < norm.ppf(0.01, 10, 3) and hi > norm.ppf(0.99, 0, 1)


def test_masses_are_normalised_cdf_differences() -> None:
    g = Gaussian(2.0, 1.5)
    edges = equal_width_edges(-1.0, 6.0, 7)
    raw = norm.cdf(edges[1:], 2.0, 1.5) - norm.cdf(edges[:-1], 2.0, 1.5)
    np.testing.assert_allclose(bin_masses(g, edges), raw / raw.sum(), rtol=1e-12)


def test_far_tail_mass_is_floored_not_zero() -> None:
    g = Gaussian(0.0, 0.1)
    edges = equal_width_edges(-1.0, 100.0, 10)  # bins far above the mean: cdf diff = 0
    m = bin_masses(g, edges)
    assert m.min() > 0
    assert m[-1] == pytest.approx(MASS_FLOOR / (1 + 9 * MASS_FLOOR), rel=1e-6)


def test_edges_equal_width() -> None:
    e = equal_width_edges(-2.0, 8.0, 5)
    np.testing.assert_allclose(np.diff(e), 2.0)


def test_bin_index_half_open_and_edge_bins() -> None:
    edges = np.array([0.0, 1.0, 2.0, 3.0])
    x = np.array([-100.0, -1e-9, 0.0, 0.999, 1.0, 2.5, 3.0, 3.0001, 1e9, -np.inf, np.inf])
    np.testing.assert_array_equal(bin_index(x, edges), [0, 0, 0, 0, 1, 2, 2, 2, 2, 0, 2])
    assert bin_index(np.nan, edges) == -1


def test_out_of_support_evidence_equals_edge_bin_evidence() -> None:
    df = synthetic_frames(10, separation=1.0)
    model = fit_model(df, df["label"], k=6)
    from socialdrive.intent.posterior import posterior_yield

    e = {n: model.variables[n].edges for n in ("SVO", "RA", "RV", "RD")}
    below = {n: [e[n][0] - 1e3] for n in e}
    above = {n: [e[n][-1] + 1e3] for n in e}
    # SVO beyond its support but inside its physical range [0, 90]
    assert 0.0 < e["SVO"][0] and e["SVO"][-1] < 90.0
    below["SVO"], above["SVO"] = [0.0], [90.0]
    first_bin = {n: [0.5 * (e[n][0] + e[n][1])] for n in e}
    last_bin = {n: [0.5 * (e[n][-2] + e[n][-1])] for n in e}
    assert posterior_yield(model, below)[0] == posterior_yield(model, first_bin)[0]
    assert posterior_yield(model, above)[0] == posterior_yield(model, last_bin)[0]
    assert posterior_yield(model, below)[0] != posterior_yield(model, above)[0]


def test_fit_gaussian_is_maximum_likelihood() -> None:
    x = np.array([1.0, 2.0, 3.0, 6.0, np.nan])
    g = fit_gaussian(x)
    assert g.mu == pytest.approx(3.0)
    assert g.sigma == pytest.approx(np.std([1, 2, 3, 6], ddof=0))


def test_fit_gaussian_constant_and_too_few() -> None:
    assert fit_gaussian([5.0, 5.0, 5.0]).sigma > 0
    with pytest.raises(ValueError, match="need >= 2"):
        fit_gaussian([1.0, np.nan])


@pytest.mark.parametrize("p1,p2", [(0.0, 0.9), (0.5, 0.5), (0.6, 0.4), (0.1, 1.0)])
def test_bad_percentiles(p1: float, p2: float) -> None:
    with pytest.raises(ValueError, match="p1"):
        support_bounds([Gaussian(0, 1)], p1, p2)


@pytest.mark.parametrize("k", [0, -1, 2.5])
def test_bad_k(k: float) -> None:
    with pytest.raises(ValueError, match="k"):
        equal_width_edges(0.0, 1.0, k)  # type: ignore[arg-type]


def test_wider_percentiles_widen_support() -> None:
    g = {"passing": Gaussian(0, 1), "yielding": Gaussian(1, 1)}
    narrow = discretise_variable("X", g, 10, 0.05, 0.95)
    wide = discretise_variable("X", g, 10, 0.001, 0.999)
    assert wide.edges[0] < narrow.edges[0] and wide.edges[-1] > narrow.edges[-1]
