"""Confidence intervals: Wilson for rates, Student-t and percentile bootstrap for means."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

Z95 = 1.959963984540054
#: bootstrap indices drawn at a time (whole rows of n, at least one): the bootstrap's memory is
#: this many indices, whatever n
BLOCK = 1 << 22


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial rate (95 % by default); (0, 1) when n == 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # at p = 0 (p = 1) the lower (upper) bound is exactly 0 (1); floating point may miss it by
    # an ulp, which would put the rate outside its own interval
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def t_interval(values) -> tuple[float, float, float]:
    """The mean and its 95 % Student-t interval (n - 1 degrees of freedom); n >= 2."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        raise ValueError(f"a t interval needs >= 2 values, got {x.size}")
    from scipy.stats import t as student_t  # (here: scipy.stats costs a second to import)

    half = float(student_t.ppf(0.975, x.size - 1)) * float(x.std(ddof=1)) / math.sqrt(x.size)
    m = float(x.mean())
    return m, m - half, m + half


def bootstrap_mean(values, n_boot: int = 2000, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = np.concatenate([x[idx].mean(axis=1) for idx in resample_blocks(rng, x.size, n_boot)])
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def resample_blocks(rng: np.random.Generator, n: int, n_boot: int) -> Iterator[np.ndarray]:
    """The indices of `n_boot` resamples of n, ``rng.integers(0, n, size=(n_boot, n))``, a block
    of rows at a time (at most `BLOCK` indices, at least one row): the same indices as that one
    draw (the generator draws them one after the other, however the draw is split)."""
    rows = max(1, BLOCK // max(n, 1))
    for start in range(0, n_boot, rows):
        yield rng.integers(0, n, size=(min(rows, n_boot - start), n))


#: the power the highway-env check is sized for (`episodes_to_detect`)
POWER = 0.8


def episodes_to_detect(p_ref: float, n_ref: int, delta: float, z_alpha: float = Z95,
                       power: float = POWER) -> float:
    """The episodes a second evaluation needs to see a rate `delta` away from a reference rate
    `p_ref` measured on `n_ref` episodes: a two-sided test of two independent rates at 5 %
    (`z_alpha`) with probability `power`, unpooled normal approximation,
    (z_a + z_b)^2 (p q / n_ref + p' q' / n) <= delta^2, with p' = p_ref -+ delta, whichever
    has the larger variance. `inf` when even infinitely many cannot (the reference's own
    variance is too large)."""
    from scipy.stats import norm

    if not 0.0 <= p_ref <= 1.0 or n_ref < 1 or not 0.0 < delta < 1.0:
        raise ValueError(f"p_ref {p_ref!r} in [0, 1], n_ref {n_ref!r} >= 1, delta {delta!r} in "
                         f"(0, 1) wanted")
    z = z_alpha + float(norm.ppf(power))
    room = (delta / z) ** 2 - p_ref * (1 - p_ref) / n_ref
    other = max(p * (1 - p) for p in (min(1.0, p_ref + delta), max(0.0, p_ref - delta)))
    return math.inf if room <= 0 else other / room


def mean_rate_difference(pairs) -> tuple[float, float, float]:
    """The mean over k pairs of independent rates of their differences p_a - p_b, and its 95 %
    normal interval: each pair's variance p_a q_a / n_a + p_b q_b / n_b (unpooled), the mean's
    the sum of the k variances over k^2. `pairs`: (p_a, n_a, p_b, n_b) each, k >= 1. A pair
    whose two rates are both 0 or both 1 adds no variance (the interval then rests on the
    others)."""
    rows = [tuple(map(float, p)) for p in pairs]
    if not rows:
        raise ValueError("mean_rate_difference: no pairs")
    for p_a, n_a, p_b, n_b in rows:
        if not (0.0 <= p_a <= 1.0 and 0.0 <= p_b <= 1.0 and n_a >= 1 and n_b >= 1):
            raise ValueError(f"rates in [0, 1] and counts >= 1 wanted, got "
                             f"{(p_a, n_a, p_b, n_b)!r}")
    k = len(rows)
    mean = sum(p_a - p_b for p_a, _, p_b, _ in rows) / k
    var = sum(p_a * (1 - p_a) / n_a + p_b * (1 - p_b) / n_b for p_a, n_a, p_b, n_b in rows)
    half = Z95 * math.sqrt(var) / k
    return mean, mean - half, mean + half
