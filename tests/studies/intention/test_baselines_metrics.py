"""Baselines (logistic regression, Gaussian naive Bayes) and the scores."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.stats import norm

from socialdrive.studies.intention.baselines import GaussianNaiveBayes, LogisticRegression
from socialdrive.studies.intention.metrics import (
    accuracy,
    brier,
    median_settle_time_s,
    roc_auc,
    settle_time_s,
)


def _data(n: int = 400, shift: float = 2.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 2, n)
    x = rng.normal(size=(n, 4)) * [8, 1, 2, 6] + y[:, None] * shift * np.array([8, 1, 2, 6])
    return x, y


def test_logreg_optimality_conditions() -> None:
    x, y = _data(shift=0.7)
    lr = LogisticRegression(l2=1.0).fit(x, y)
    z = np.column_stack([np.ones(len(x)), (x - lr.mean_) / lr.scale_])
    grad = z.T @ (lr.predict_proba(x) - y) + np.r_[0.0, lr.coef_[1:]]
    np.testing.assert_allclose(grad, 0.0, atol=1e-8)


def test_logreg_and_gnb_separate_separable_data() -> None:
    x, y = _data(shift=3.0)
    xt, yt = _data(shift=3.0, seed=1)
    for clf in (LogisticRegression(), GaussianNaiveBayes()):
        assert accuracy(yt, clf.fit(x, y).predict_proba(xt)) > 0.95


def test_gnb_matches_scipy_density() -> None:
    x, y = _data(shift=0.5)
    g = GaussianNaiveBayes(var_smoothing=0.0).fit(x, y)
    row = x[:3]
    ll = [norm.logpdf(row, x[y == c].mean(0), x[y == c].std(0)).sum(1) + np.log((y == c).mean())
          for c in (0, 1)]
    np.testing.assert_allclose(g.log_odds(row), ll[1] - ll[0], rtol=1e-10)


def test_baselines_bad_input() -> None:
    x, y = _data()
    with pytest.raises(ValueError, match="both classes"):
        LogisticRegression().fit(x, np.ones(len(x)))
    with pytest.raises(ValueError, match="non-finite"):
        GaussianNaiveBayes().fit(np.where(x > 10, np.nan, x), y)
    with pytest.raises(ValueError, match="labels"):
        GaussianNaiveBayes().fit(x, np.full(len(x), 2))


def test_auc_equals_pair_count() -> None:
    rng = np.random.default_rng(2)
    y = rng.integers(0, 2, 60)
    p = np.round(rng.random(60), 1)  # ties on purpose
    pos, neg = p[y == 1], p[y == 0]
    pairs = [(a > b) + 0.5 * (a == b) for a, b in itertools.product(pos, neg)]
    assert roc_auc(y, p) == pytest.approx(np.mean(pairs))
    assert roc_auc(y, y.astype(float)) == 1.0
    assert roc_auc(y, 1.0 - y) == 0.0
    assert np.isnan(roc_auc(np.ones(5), np.ones(5)))


def test_brier_and_accuracy() -> None:
    y = np.array([1, 0, 1, 0])
    p = np.array([0.9, 0.2, 0.5, 0.6])
    assert brier(y, p) == pytest.approx((0.01 + 0.04 + 0.25 + 0.36) / 4)
    assert accuracy(y, p) == pytest.approx(0.5)  # 0.5 counts as passing


def test_settle_time() -> None:
    frames = np.arange(100, 161)
    lc = 130.0
    p = np.full(61, 0.9)
    assert settle_time_s(p, 1, frames, lc) == pytest.approx(3.0)  # right from the start
    p[:21] = 0.2  # wrong until frame 120
    assert settle_time_s(p, 1, frames, lc) == pytest.approx(0.9)
    p[40] = 0.4  # dips once after the lane-change point (frame 140)
    assert settle_time_s(p, 1, frames, lc) == pytest.approx(-1.1)
    assert settle_time_s(p, 0, frames, lc) == -np.inf  # passing case, last frame wrong
    assert settle_time_s(1 - p, 0, frames, lc) == pytest.approx(-1.1)


def test_median_settle_ranks_never_last() -> None:
    assert median_settle_time_s([3.0, 1.0, -np.inf]) == 1.0
    assert median_settle_time_s([3.0, -np.inf, -np.inf]) == -np.inf
