"""Scores of per-frame intention probabilities: accuracy, ROC AUC, Brier, decision time."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import rankdata

from socialdrive.features.frames import FRAME_DT_S


def accuracy(y: ArrayLike, p: ArrayLike) -> float:
    """Fraction of frames with (p > 0.5) == (y == 1); p = 0.5 counts as passing."""
    yy = np.asarray(y) == 1
    return float(np.mean((np.asarray(p) > 0.5) == yy))


def roc_auc(y: ArrayLike, p: ArrayLike) -> float:
    """Area under the ROC curve (Mann-Whitney U with mid-ranks for ties); NaN if one class."""
    yy = np.asarray(y) == 1
    n1, n0 = int(yy.sum()), int((~yy).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    ranks = rankdata(np.asarray(p, dtype=np.float64))
    return float((ranks[yy].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def brier(y: ArrayLike, p: ArrayLike) -> float:
    """Mean squared error of P(yielding) against the 0/1 label."""
    return float(np.mean((np.asarray(p, dtype=np.float64) - np.asarray(y, dtype=np.float64)) ** 2))


def settle_time_s(p: ArrayLike, label: int, frames: ArrayLike, lc_frame: float,
                  dt: float = FRAME_DT_S) -> float:
    """Time before the lane-change point from which the posterior stays on the right side.

    The settling frame is the first frame from which every later frame of the case has
    ``p > 0.5`` (yielding case) or ``p < 0.5`` (passing case).  Returns
    ``(lc_frame - settling frame) * dt`` seconds: positive = settled before the lane-change
    point, negative = after it; -inf if the last frame is still on the wrong side (never
    settles).  ``p`` and ``frames`` are in time order.
    """
    pp = np.asarray(p, dtype=np.float64)
    ok = pp > 0.5 if label == 1 else pp < 0.5
    if ok.size == 0 or not ok[-1]:
        return float("-inf")
    wrong = np.flatnonzero(~ok)
    first = 0 if wrong.size == 0 else int(wrong[-1]) + 1
    return float((lc_frame - np.asarray(frames, dtype=np.float64)[first]) * dt)


def median_settle_time_s(times: ArrayLike) -> float:
    """Median over cases, never-settled cases (-inf) ranked last; -inf if they are the median."""
    t = np.asarray(times, dtype=np.float64)
    return float(np.median(t)) if t.size else float("nan")
