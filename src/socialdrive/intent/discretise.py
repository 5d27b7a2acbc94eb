"""Gaussian class-conditional densities and their discretisation, paper eq. (5)-(10).

For one evidence variable Y (SVO, RA, RV or RD):

1. fit ``Y | I = c ~ N(mu_c, sigma_c^2)`` by maximum likelihood per class c (eq. 5):
   mu = sample mean, sigma = population standard deviation (ddof = 0, the ML estimate);
2. support ``[l0, uk]`` with ``l0 = min_c PPF_c(p1)`` and ``uk = max_c PPF_c(p2)`` (eq. 7-8,
   "inf" / "sup" over the classes), ``PPF_c(p) = mu_c + sigma_c * Phi^-1(p)`` (eq. 8);
3. ``k`` equal-width bins over ``[l0, uk]`` (the paper fixes neither the bin widths nor k;
   equal width keeps every bin's meaning readable in the units of the variable);
4. per class, bin masses ``F_c(u_i) - F_c(l_i)`` (eq. 9), normalised to sum to 1 (eq. 10).

Bin lookup (:func:`bin_index`): bins are half open ``[l_i, u_i)``, the last one closed.
Evidence below ``l0`` falls in bin 0, evidence above ``uk`` in bin k-1 (the edge bins),
which is what a sensor reading outside the fitted support should mean: "as extreme as
the most extreme bin".  The CPT masses, however, are those of eq. (9) (the mass inside the
bin only), as in the paper, so out-of-support evidence counts as much as edge-bin evidence.

Zero masses: a class whose Gaussian lies far outside a bin gets mass that underflows to 0.
A zero in a CPT row would let a single variable veto the other three, and two zeros in the
same bin (both classes) would make the posterior 0/0.  Every mass is therefore floored at
:data:`MASS_FLOOR` before the normalisation of eq. (10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import log_ndtr, ndtri

#: Lower bound on every bin mass before normalisation (see the module docstring).
MASS_FLOOR = 1e-12
#: Most bins per evidence variable.  The paper uses about 10; with bins narrower than a
#: hundredth of the support the CPT only resolves the fitted Gaussian more finely (the
#: masses come from it, not from counts), while the model file grows linearly (k = 10^6
#: wrote 700 MB in 45 s).  1000 leaves two orders of magnitude of head room.
MAX_K = 1000
#: Lower bound on a fitted sigma, relative to max(1, |mu|): a constant feature would
#: otherwise give sigma = 0 and a degenerate (zero-width) support.
SIGMA_FLOOR_REL = 1e-6


@dataclass(frozen=True)
class Gaussian:
    """One class-conditional normal density N(mu, sigma^2)."""

    mu: float
    sigma: float

    def ppf(self, p: float) -> float:
        """Percent-point function (eq. 8): mu + sigma * Phi^-1(p)."""
        return float(self.mu + self.sigma * ndtri(p))

    def cdf(self, x: ArrayLike) -> np.ndarray:
        """Cumulative distribution function F(x)."""
        return np.exp(log_ndtr((np.asarray(x, dtype=np.float64) - self.mu) / self.sigma))


def fit_gaussian(values: ArrayLike, name: str = "values") -> Gaussian:
    """Maximum-likelihood Gaussian (mean, ddof=0 std) of the finite values.

    Raises:
        ValueError: fewer than 2 finite values.
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size < 2:
        raise ValueError(f"cannot fit a Gaussian to {name}: {x.size} finite value(s), need >= 2")
    mu = float(x.mean())
    sigma = float(x.std(ddof=0))
    sigma = max(sigma, SIGMA_FLOOR_REL * max(1.0, abs(mu)))
    return Gaussian(mu, sigma)


def support_bounds(gaussians: list[Gaussian], p1: float, p2: float) -> tuple[float, float]:
    """(l0, uk): the lowest PPF(p1) and the highest PPF(p2) over the classes (eq. 7)."""
    check_percentiles(p1, p2)
    lo = min(g.ppf(p1) for g in gaussians)
    hi = max(g.ppf(p2) for g in gaussians)
    return lo, hi


def check_percentiles(p1: float, p2: float) -> None:
    """Raise ValueError unless 0 < p1 < p2 < 1."""
    if not (0.0 < p1 < p2 < 1.0):
        raise ValueError(f"need 0 < p1 < p2 < 1, got p1={p1}, p2={p2}")


def check_k(k: object, name: str = "k") -> int:
    """``k`` as an int; ValueError naming ``name`` unless it is an integer in 1..MAX_K."""
    number = isinstance(k, int | float | np.integer | np.floating) and not isinstance(k, bool)
    whole = number and np.isfinite(k) and float(k).is_integer()  # type: ignore[arg-type]
    if not whole or not 1 <= int(k) <= MAX_K:  # type: ignore[call-overload]
        shown = (int(k) if whole else float(k)) if number else k  # type: ignore[arg-type]
        raise ValueError(f"{name} (bins per evidence variable) must be an integer in "
                         f"1..{MAX_K}, got {shown!r}")
    return int(k)  # type: ignore[call-overload]


def equal_width_edges(lo: float, hi: float, k: int) -> np.ndarray:
    """k + 1 equally spaced bin edges from lo to hi (1 <= k <= MAX_K)."""
    k = check_k(k)
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"support must be finite with hi > lo, got [{lo}, {hi}]")
    return np.linspace(lo, hi, int(k) + 1)


def bin_masses(g: Gaussian, edges: ArrayLike) -> np.ndarray:
    """Normalised bin probabilities of one class (eq. 9-10), floored at MASS_FLOOR."""
    e = np.asarray(edges, dtype=np.float64)
    cdf = g.cdf(e)
    # Use the survival side for bins above the mean: 1 - F loses digits in the upper tail.
    sf = g.cdf(2.0 * g.mu - e)  # = 1 - F(e) by symmetry
    mass_low = cdf[1:] - cdf[:-1]
    mass_high = sf[:-1] - sf[1:]
    mass = np.where(e[:-1] >= g.mu, mass_high, mass_low)
    mass = np.maximum(mass, MASS_FLOOR)
    return mass / mass.sum()


def bin_index(values: ArrayLike, edges: ArrayLike) -> np.ndarray:
    """Bin of each value: ``[l_i, u_i)`` bins, the last closed; outside -> edge bins.

    NaN values map to -1 (missing evidence); callers decide what that means.
    """
    x = np.asarray(values, dtype=np.float64)
    e = np.asarray(edges, dtype=np.float64)
    idx = np.searchsorted(e[1:-1], x, side="right")
    return np.where(np.isnan(x), -1, idx)
