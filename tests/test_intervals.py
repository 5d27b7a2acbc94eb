"""`socialdrive.intervals` against independent references: scipy's Wilson interval, scipy's
Student-t interval, scipy's percentile bootstrap on the same resamples, and the coverage of the bootstrap interval."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binomtest, bootstrap, norm, sem
from scipy.stats import t as student_t

from socialdrive import intervals
from socialdrive.intervals import Z95, bootstrap_mean, t_interval, wilson

KN = [(0, 1), (1, 1), (0, 10), (10, 10), (3, 10), (1, 2), (7, 13), (50, 100), (0, 5000),
      (1, 5000), (2500, 5000), (4999, 5000), (5000, 5000)]


def test_z95_is_the_normal_quantile():
    assert Z95 == pytest.approx(norm.ppf(0.975), abs=1e-15)


@pytest.mark.parametrize("k, n", KN)
def test_wilson_is_scipys(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


@pytest.mark.parametrize("level", [0.9, 0.99])
def test_wilson_at_other_levels_is_scipys(level):
    z = float(norm.ppf(0.5 + level / 2))
    for k, n in KN:
        ci = binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
        assert wilson(k, n, z=z) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_by_hand():
    # k = 3, n = 10: centre (0.3 + z^2/20) / (1 + z^2/10), half z sqrt(0.021 + z^2/400) / (1 + z^2/10)
    z2 = 1.959963984540054 ** 2
    centre = (0.3 + z2 / 20) / (1 + z2 / 10)
    half = 1.959963984540054 * np.sqrt(0.021 + z2 / 400) / (1 + z2 / 10)
    assert wilson(3, 10) == pytest.approx((centre - half, centre + half), abs=1e-15)
    assert wilson(0, 0) == (0.0, 1.0)  # no episodes: no information


@pytest.mark.parametrize("seed", [0, 1, 7])
@pytest.mark.parametrize("n", [5, 40, 300])
def test_bootstrap_is_scipys_percentile_bootstrap_on_the_same_resamples(seed, n):
    """scipy draws its resamples as `rng.integers(0, n, (n_resamples, n))`, as we do: with the
    same seed the intervals agree to rounding."""
    x = np.random.default_rng(100 + n).gamma(2.0, 3.0, size=n)
    ref = bootstrap((x,), np.mean, n_resamples=2000, method="percentile",
                    confidence_level=0.95, rng=np.random.default_rng(seed), vectorized=True)
    ci = ref.confidence_interval
    assert bootstrap_mean(x, seed=seed) == pytest.approx((ci.low, ci.high), rel=1e-12, abs=1e-12)


def test_bootstrap_covers_the_true_mean_95_percent_of_the_time():
    """Over 3000 normal samples of 50 the default interval holds the true mean 92.5-96.5 % of
    the time.  A 95 % percentile bootstrap covers about 94 % at n = 50 (it uses z, not t, and
    the biased sd): 3.5 standard errors (0.43 %) above the band's floor; a 90 % one covers about
    89 %, 6 standard errors below it.  Fixed seeds: the outcome is fixed (93.8 % today)."""
    rng = np.random.default_rng(2024)
    reps, n, mu = 3000, 50, 3.0
    hits = 0
    for r in range(reps):
        x = rng.normal(mu, 2.0, size=n)
        lo, hi = bootstrap_mean(x, n_boot=400, seed=r)
        hits += lo <= mu <= hi
    assert 0.925 <= hits / reps <= 0.965, hits / reps


def test_bootstrap_of_nothing_is_nan():
    assert all(np.isnan(bootstrap_mean([])))


@pytest.mark.parametrize("n", [1, 7, 300])
def test_bootstrap_drawn_a_block_at_a_time_is_the_one_draw(monkeypatch, n):
    """The resamples drawn a few rows at a time (3 rows, or 1 row of n > BLOCK) give the
    interval of the one (n_boot, n) draw, to the last bit."""
    x = np.random.default_rng(n).gamma(2.0, 3.0, size=n)
    rng = np.random.default_rng(5)
    means = x[rng.integers(0, n, size=(2000, n))].mean(axis=1)
    whole = tuple(float(q) for q in np.quantile(means, [(1 - 0.95) / 2, 1 - (1 - 0.95) / 2]))
    for block in (3 * n, 2):
        monkeypatch.setattr(intervals, "BLOCK", block, raising=False)
        assert bootstrap_mean(x, seed=5) == whole


def test_the_bootstraps_memory_does_not_grow_with_the_sample():
    """100k values, 200 resamples: the (200, 100k) draw would hold 160 MB of indices and as
    much of resampled values; a block at a time, a few BLOCKs of 8 bytes."""
    from tests.memory import peak_bytes

    x = np.random.default_rng(0).normal(size=100_000)
    peak = peak_bytes(lambda: bootstrap_mean(x, n_boot=200))
    assert peak < 3 * 8 * (1 << 22), peak


def test_episodes_to_detect_a_value_worked_by_hand_and_its_power_by_simulation():
    """p = 0.95 on 5000 episodes, a 2-point difference: (1.96 + 0.8416)^2 = 7.8489;
    0.02^2 / 7.8489 = 5.0963e-5; minus 0.95 * 0.05 / 5000 = 9.5e-6 -> 4.1463e-5; the larger
    variance of 0.93 and 0.97 is 0.93 * 0.07 = 0.0651 -> 0.0651 / 4.1463e-5 = 1570.1. Then
    two binomial samples of those sizes, 2 points apart, tested at 5 %: rejected 80 % of the
    time."""
    from socialdrive.intervals import episodes_to_detect

    n = episodes_to_detect(0.95, 5000, 0.02)
    assert n == pytest.approx(1570.1, abs=0.5)
    rng = np.random.default_rng(0)
    m, n2 = 40_000, int(np.ceil(n))
    a, b = rng.binomial(5000, 0.95, m) / 5000, rng.binomial(n2, 0.93, m) / n2
    z = (a - b) / np.sqrt(a * (1 - a) / 5000 + b * (1 - b) / n2)
    assert np.mean(np.abs(z) > 1.959964) == pytest.approx(0.80, abs=0.015)
    assert episodes_to_detect(0.5, 1000, 0.02) == float("inf")  # the reference alone is too wide
    with pytest.raises(ValueError, match="delta"):
        episodes_to_detect(0.5, 1000, 0.0)


def test_t_interval_is_scipys():
    x = [0.91, 0.95, 0.97, 0.80, 0.99]
    m, lo, hi = t_interval(x)
    ref = student_t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=sem(x))
    assert m == pytest.approx(np.mean(x)) and (lo, hi) == pytest.approx(ref)


def test_mean_rate_difference_a_value_worked_by_hand_and_its_coverage_by_simulation():
    """(0.80 of 1000, 0.78 of 5000) and (0.95 of 2000, 0.96 of 5000): differences 0.02 and
    -0.01, mean 0.005; variances 0.8*0.2/1000 + 0.78*0.22/5000 = 1.9432e-4 and
    0.95*0.05/2000 + 0.96*0.04/5000 = 3.143e-5, sum 2.2575e-4, sqrt 0.015025, over 2 pairs
    0.0075125, times 1.96: 0.014724. Then six pairs of equal true rates: the interval holds 0
    about 95 % of the time."""
    from socialdrive.intervals import mean_rate_difference

    m, lo, hi = mean_rate_difference([(0.80, 1000, 0.78, 5000), (0.95, 2000, 0.96, 5000)])
    assert m == pytest.approx(0.005)
    assert (lo, hi) == pytest.approx((0.005 - 0.014724, 0.005 + 0.014724), abs=2e-6)
    rng = np.random.default_rng(1)
    true = np.array([0.75, 0.9, 0.95, 0.76, 0.92, 0.97])
    n_a, n_b = np.array([5000, 2655, 1298, 5000, 2911, 1571]), 5000
    covered = 0
    for _ in range(4000):
        a, b = rng.binomial(n_a, true) / n_a, rng.binomial(n_b, true) / n_b
        _, lo, hi = mean_rate_difference(zip(a, n_a, b, [n_b] * 6, strict=True))
        covered += lo <= 0 <= hi
    assert covered / 4000 == pytest.approx(0.95, abs=0.012)
    with pytest.raises(ValueError, match="no pairs"):
        mean_rate_difference([])
    with pytest.raises(ValueError, match="rates in"):
        mean_rate_difference([(1.2, 10, 0.5, 10)])
