"""Per-frame and filtered posteriors over an interaction."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import expit, logit

from socialdrive.intent.model import IntentModel, fit_model
from socialdrive.intent.posterior import log_likelihood_ratio, posterior_yield
from socialdrive.intent.synthetic import synthetic_frames
from socialdrive.intent.temporal import filter_log_odds, posterior_sequence


@pytest.fixture(scope="module")
def model_and_case() -> tuple[IntentModel, object]:
    df = synthetic_frames(12, separation=1.0, seed=5)
    m = fit_model(df, df["label"])
    return m, df[df["case_id"] == "case000"]


def test_frame_mode_is_per_frame_posterior(model_and_case: tuple) -> None:
    m, case = model_and_case
    np.testing.assert_array_equal(posterior_sequence(m, case, "frame"), posterior_yield(m, case))


def test_naive_limit_is_recursive_bayes(model_and_case: tuple) -> None:
    m, case = model_and_case
    p = posterior_sequence(m, case, "filter", temper=1.0, forget=1.0, eps=1e-300)
    llr = log_likelihood_ratio(m, case)
    expected = expit(np.clip(m.prior_log_odds + np.cumsum(llr), logit(1e-300), logit(1 - 1e-16)))
    np.testing.assert_allclose(p, expected, rtol=1e-12)


def test_constant_evidence_converges_to_frame_posterior(model_and_case: tuple) -> None:
    m, case = model_and_case
    row = case.iloc[[10]]
    const = row.loc[row.index.repeat(200)]
    p_filter = posterior_sequence(m, const, "filter")
    p_frame = posterior_sequence(m, const, "frame")[0]
    assert p_filter[-1] == pytest.approx(p_frame, abs=1e-6)
    # never beyond the per-frame posterior on the way (monotone approach from the prior)
    lo, hi = sorted((float(expit(m.prior_log_odds)), float(p_frame)))
    assert np.all((p_filter >= lo - 1e-12) & (p_filter <= hi + 1e-12))


def test_naive_filter_is_overconfident_guarded_is_not(model_and_case: tuple) -> None:
    m, case = model_and_case
    naive = posterior_sequence(m, case, "filter", temper=1.0, forget=1.0, eps=1e-300)
    guarded = posterior_sequence(m, case, "filter")
    # 61 correlated frames multiplied as independent: the naive filter ends (near) certain
    assert min(naive[-1], 1 - naive[-1]) < 1e-6
    assert 1e-3 <= guarded.min() and guarded.max() <= 1 - 1e-3


def test_clip_bounds(model_and_case: tuple) -> None:
    m, _ = model_and_case
    llr = np.full(50, 30.0)
    out = filter_log_odds(llr, 0.0, temper=1.0, forget=1.0, eps=0.01)
    assert out.max() == pytest.approx(logit(0.99))
    out = filter_log_odds(-llr, 0.0, temper=1.0, forget=1.0, eps=0.01)
    assert out.min() == pytest.approx(logit(0.01))


def test_forgetting_recovers_after_a_change() -> None:
    llr = np.concatenate([np.full(30, -3.0), np.full(30, 3.0)])
    out = filter_log_odds(llr, 0.0)
    assert out[29] < 0 < out[-1]


def test_batched_filter_matches_single() -> None:
    rng = np.random.default_rng(0)
    llr = rng.normal(size=(40, 3))
    batched = filter_log_odds(llr, 0.2)
    for j in range(3):
        np.testing.assert_allclose(batched[:, j], filter_log_odds(llr[:, j], 0.2))


@pytest.mark.parametrize("kw", [{"temper": 0.0}, {"temper": 1.5}, {"forget": -0.1},
                                {"forget": 1.1}, {"eps": 0.0}, {"eps": 0.5}])
def test_bad_filter_parameters(kw: dict) -> None:
    with pytest.raises(ValueError):
        filter_log_odds(np.zeros(3), 0.0, **kw)


def test_bad_mode(model_and_case: tuple) -> None:
    m, case = model_and_case
    with pytest.raises(ValueError, match="mode"):
        posterior_sequence(m, case, "smooth")  # type: ignore[arg-type]
