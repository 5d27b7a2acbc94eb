"""Baseline per-frame classifiers on (SVO, RA, RV, RD), numpy/scipy only.

* :class:`LogisticRegression`: L2-penalised logistic regression on standardised features,
  fitted by Newton's method (IRLS).
* :class:`GaussianNaiveBayes`: the paper's model without discretisation: the same
  class-conditional ML Gaussians and prior, with densities instead of bin masses.

Both expose ``fit(X, y) -> self`` and ``log_odds(X)`` / ``predict_proba(X)`` returning
log P(yielding|x)/P(passing|x) and P(yielding | x) per row; ``X`` has shape (n, 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import expit

from socialdrive.intent.labels import parse_labels


def _as_xy(X: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(X, dtype=np.float64)
    t = parse_labels(y).astype(np.float64)
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise ValueError(f"X must be (n, d) with n = len(y), got {x.shape} and {t.shape}")
    if not np.isfinite(x).all():
        raise ValueError("X has non-finite values")
    if t.min() == t.max():
        raise ValueError("both classes are needed to fit")
    return x, t


@dataclass
class LogisticRegression:
    """L2 logistic regression on standardised features (intercept not penalised).

    Minimises ``sum_i logloss_i + l2 / 2 * ||w||^2`` (``l2 = 1`` is scikit-learn's default
    ``C = 1``), by Newton steps until the step is below ``tol``.
    """

    l2: float = 1.0
    max_iter: int = 100
    tol: float = 1e-10
    mean_: np.ndarray = field(default_factory=lambda: np.zeros(0))
    scale_: np.ndarray = field(default_factory=lambda: np.zeros(0))
    coef_: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def fit(self, X: ArrayLike, y: ArrayLike) -> LogisticRegression:
        """Fit on rows X (n, d) and labels y (1 = yielding)."""
        x, t = _as_xy(X, y)
        self.mean_ = x.mean(axis=0)
        sd = x.std(axis=0)
        self.scale_ = np.where(sd > 0, sd, 1.0)
        z = np.column_stack([np.ones(len(x)), (x - self.mean_) / self.scale_])
        w = np.zeros(z.shape[1])
        penalty = np.full(z.shape[1], self.l2)
        penalty[0] = 0.0
        for _ in range(self.max_iter):
            p = expit(z @ w)
            grad = z.T @ (p - t) + penalty * w
            hess = (z * (p * (1 - p))[:, None]).T @ z + np.diag(penalty) + 1e-12 * np.eye(len(w))
            step = np.linalg.solve(hess, grad)
            w -= step
            if np.abs(step).max() < self.tol:
                break
        self.coef_ = w
        return self

    def log_odds(self, X: ArrayLike) -> np.ndarray:
        """Linear predictor (log-odds of yielding) per row."""
        x = np.asarray(X, dtype=np.float64)
        return self.coef_[0] + ((x - self.mean_) / self.scale_) @ self.coef_[1:]

    def predict_proba(self, X: ArrayLike) -> np.ndarray:
        """P(yielding | x) per row."""
        return expit(self.log_odds(X))


@dataclass
class GaussianNaiveBayes:
    """Gaussian naive Bayes: per-class ML mean and variance per feature, prior from counts.

    ``var_smoothing`` adds that fraction of the largest feature variance to every variance
    (as scikit-learn does) so that a constant feature does not give a zero variance.
    """

    var_smoothing: float = 1e-9
    prior_: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mu_: np.ndarray = field(default_factory=lambda: np.zeros(0))
    var_: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def fit(self, X: ArrayLike, y: ArrayLike) -> GaussianNaiveBayes:
        """Fit on rows X (n, d) and labels y (1 = yielding)."""
        x, t = _as_xy(X, y)
        eps = self.var_smoothing * max(float(x.var(axis=0).max()), 1e-300)
        cls = [x[t == c] for c in (0.0, 1.0)]
        self.prior_ = np.array([len(c) for c in cls], dtype=np.float64) / len(x)
        self.mu_ = np.stack([c.mean(axis=0) for c in cls])
        self.var_ = np.stack([c.var(axis=0) for c in cls]) + eps
        return self

    def log_likelihood_ratio(self, X: ArrayLike) -> np.ndarray:
        """sum_j log N(x_j; yielding) - log N(x_j; passing) per row."""
        x = np.asarray(X, dtype=np.float64)
        ll = [-0.5 * (np.log(2 * np.pi * self.var_[c]) + (x - self.mu_[c]) ** 2 / self.var_[c])
              for c in (0, 1)]
        return (ll[1] - ll[0]).sum(axis=1)

    @property
    def prior_log_odds(self) -> float:
        """log P(yielding) - log P(passing)."""
        return float(np.log(self.prior_[1]) - np.log(self.prior_[0]))

    def log_odds(self, X: ArrayLike) -> np.ndarray:
        """Posterior log-odds of yielding per row."""
        return self.prior_log_odds + self.log_likelihood_ratio(X)

    def predict_proba(self, X: ArrayLike) -> np.ndarray:
        """P(yielding | x) per row."""
        return expit(self.log_odds(X))
