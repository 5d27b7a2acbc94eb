"""`socialdrive.studies.intention.splits`: scores per group of cases and per time bin, worked by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from socialdrive.intervals import wilson
from socialdrive.studies.intention.metrics import roc_auc
from socialdrive.studies.intention.splits import (
    case_bootstrap,
    split_scores,
    time_bin_index,
    weighted_auc,
)


def test_time_bins_in_frame_units() -> None:
    rel = np.array([-31, -30, -21, -20, -11, -10, -1, 0, 9, 10, 30, 31])
    assert time_bin_index(rel).tolist() == [-1, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, -1]


def _hand_table() -> tuple[pd.DataFrame, pd.Series, pd.Series]:
    # case A: yielding, label = outcome, lc 30, frames 0..40 step 10 (t = -3, -2, -1, 0, +1 s)
    # case B: passing, label = outcome, the same frames; case C: yielding, label != outcome,
    # lc 5, frames 0, 5, 15 (t = -0.5, 0, +1 s)
    rows = ([("A", f, 1, p) for f, p in zip(range(0, 50, 10), (0.9, 0.2, 0.8, 0.7, 0.6), strict=True)]
            + [("B", f, 0, p) for f, p in zip(range(0, 50, 10), (0.1, 0.3, 0.6, 0.4, 0.2), strict=True)]
            + [("C", f, 1, p) for f, p in zip((0, 5, 15), (0.3, 0.4, 0.9), strict=True)])
    pred = pd.DataFrame(rows, columns=["case_id", "frame", "label", "m"])
    lc = pd.Series({"A": 30.0, "B": 30.0, "C": 5.0})
    groups = pd.Series({"A": "True", "B": "True", "C": "False"}, name="label_matches_outcome")
    return pred, lc, groups


def test_split_counts_accuracy_auc_brier_by_hand() -> None:
    pred, lc, groups = _hand_table()
    t = split_scores(pred, lc, groups, methods=["m"], n_boot=50).set_index(["group", "time_bin"])
    # correct per frame: A 1 0 1 1 1, B 1 1 0 1 1, C 0 0 1
    assert t.loc[("all", "all"), ["cases", "frames"]].tolist() == [3, 13]
    assert t.loc[("all", "all"), "accuracy"] == pytest.approx(9 / 13)
    assert t.loc[("True", "all"), "accuracy"] == pytest.approx(8 / 10)
    assert t.loc[("False", "all"), "accuracy"] == pytest.approx(1 / 3)
    assert t.loc[("all", "-3..-2 s"), ["cases", "frames", "accuracy"]].tolist() == [2, 2, 1.0]
    assert t.loc[("True", "-2..-1 s"), "accuracy"] == pytest.approx(0.5)
    assert t.loc[("all", "-1..+0 s"), ["cases", "frames"]].tolist() == [3, 3]  # A, B and C's t=-0.5
    assert t.loc[("all", "-1..+0 s"), "accuracy"] == pytest.approx(1 / 3)
    assert t.loc[("all", "+0..+1 s"), "accuracy"] == pytest.approx(2 / 3)
    assert t.loc[("all", "+1..+3 s"), "accuracy"] == pytest.approx(1.0)
    assert ("False", "-3..-2 s") not in t.index  # C has no frame there
    # AUC of A (positives) vs B (negatives): 5 + 1.5 + 5 + 5 + 4.5 = 21 of 25 pairs
    assert t.loc[("True", "all"), "auc"] == pytest.approx(21 / 25)
    # Brier of A and B: (0.94 + 0.66) / 10
    assert t.loc[("True", "all"), "brier"] == pytest.approx(0.16)
    lo, hi = wilson(8, 10)
    assert t.loc[("True", "all"), ["acc_wilson_lo", "acc_wilson_hi"]].tolist() == [lo, hi]


def test_wilson_against_scipy() -> None:
    for k, n in ((0, 7), (3, 10), (9, 13), (91, 399), (50, 50)):
        ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_weighted_auc_is_roc_auc_and_mann_whitney() -> None:
    rng = np.random.default_rng(1)
    y = rng.integers(0, 2, 300)
    p = np.round(rng.random(300) * 0.5 + 0.3 * y, 2)  # ties on purpose
    ones = np.ones((1, 300))
    u = stats.mannwhitneyu(p[y == 1], p[y == 0]).statistic
    assert weighted_auc(y, p, ones)[0] == pytest.approx(u / ((y == 1).sum() * (y == 0).sum()))
    assert weighted_auc(y, p, ones)[0] == pytest.approx(roc_auc(y, p))
    w = rng.integers(0, 4, 300)
    rep = np.repeat(np.arange(300), w)
    assert weighted_auc(y, p, w[None, :])[0] == pytest.approx(roc_auc(y[rep], p[rep]))


def test_case_bootstrap_against_scipy_bootstrap() -> None:
    """One frame per case: the case bootstrap is the ordinary percentile bootstrap."""
    rng = np.random.default_rng(2)
    n = 200
    y = rng.integers(0, 2, n)
    p = np.clip(0.5 + 0.3 * (y - 0.5) + rng.normal(0, 0.3, n), 0, 1)
    (alo, ahi), (ulo, uhi) = case_bootstrap(y, p, np.arange(n), n, n_boot=4000, seed=3)
    correct = ((p > 0.5) == (y == 1)).astype(float)
    ref = stats.bootstrap((correct,), np.mean, n_resamples=4000, method="percentile",
                          random_state=4).confidence_interval
    assert (alo, ahi) == pytest.approx((ref.low, ref.high), abs=0.015)
    ref = stats.bootstrap((y, p), roc_auc, paired=True, vectorized=False, n_resamples=2000,
                          method="percentile", random_state=4).confidence_interval
    assert (ulo, uhi) == pytest.approx((ref.low, ref.high), abs=0.02)


def test_missing_group_or_lane_change_is_refused() -> None:
    pred, lc, groups = _hand_table()
    with pytest.raises(ValueError, match="no group for case"):
        split_scores(pred, lc, groups.drop("C"), methods=["m"], n_boot=5)
    with pytest.raises(ValueError, match="no lane-change frame"):
        split_scores(pred, lc.drop("A"), groups, methods=["m"], n_boot=5)
