"""Vectorised posterior P(I = yielding | E) over batches of evidence (numpy only).

For the naive-Bayes network of eq. (11), the posterior log-odds of a row of evidence is

    log P(y | E) / P(p | E) = log P(y)/P(p) + sum_Y [log P(Y in b_Y | y) - log P(Y in b_Y | p)]

(eq. 12-14; P(E) cancels), with b_Y the bin of the evidence value.  The per-bin log-ratios
are precomputed in :attr:`IntentModel.log_ratio`, so a batch costs one ``searchsorted`` and
one gather per variable plus a logistic.  This is exactly what pyAgrum's LazyPropagation
computes on the same network (checked to 1e-9 in the tests).

Missing evidence: a NaN value means "not observed": the variable contributes nothing (it is
marginalised out, as in pyAgrum when no evidence is set on the node).

Impossible evidence is refused (ValueError naming the variable, the value and the range),
not binned: an SVO angle outside [0, 90] degrees (eq. 2 limits it there; it would land in
an edge bin and count as the most extreme SVO seen), and +-inf in any variable.  Values
outside the fitted support but physically possible still go to the edge bins.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import expit

from socialdrive.features.interaction import EVIDENCE_RANGE, EVIDENCE_UNITS, FEATURES
from socialdrive.intent.model import IntentModel
from socialdrive.text import plain_number

Evidence = Mapping[str, ArrayLike] | ArrayLike


def _range_text(name: str) -> str:
    lo, hi = EVIDENCE_RANGE[name]
    if np.isinf(lo) and np.isinf(hi):
        return "a finite number (NaN means not observed)"
    return f"in [{lo:g}, {hi:g}] {EVIDENCE_UNITS[name]} (NaN means not observed)"


def check_evidence_value(name: str, value: float, option: str | None = None) -> None:
    """One evidence value; ValueError naming it (or the CLI ``option``) unless NaN or in
    :data:`EVIDENCE_RANGE` (and finite)."""
    x = float(value)
    lo, hi = EVIDENCE_RANGE[name]
    if not np.isnan(x) and (np.isinf(x) or not lo <= x <= hi):
        label = option or f"evidence {name}"
        raise ValueError(f"{label} {plain_number(x)}: outside the range of {name}; allowed: "
                         f"{_range_text(name)}")


def _limits(names: tuple[str, ...]) -> tuple[tuple[str, float, float, bool], ...]:
    return tuple((n, *EVIDENCE_RANGE[n], not np.isinf(EVIDENCE_RANGE[n]).all()) for n in names)


#: (name, low, high, bounded) per variable in FEATURES order, for the per-call check.
_LIMITS = _limits(FEATURES)


def check_evidence(cols: list[np.ndarray], names: tuple[str, ...] = FEATURES) -> None:
    """Raise ValueError on a value outside :data:`EVIDENCE_RANGE` (NaN is allowed)."""
    limits = _LIMITS if names == FEATURES else _limits(names)
    for (name, lo, hi, bounded), x in zip(limits, cols, strict=True):
        # fast path first (this runs at every simulator step); fmin/fmax skip NaN
        if x.size == 0:
            continue
        if bounded:
            low, high = np.fmin.reduce(x, axis=None), np.fmax.reduce(x, axis=None)
            if not (low < lo or high > hi or math.isinf(low) or math.isinf(high)):
                continue
        elif not np.isinf(x).any():
            continue
        bad = np.isinf(x) | (x < lo) | (x > hi)
        if not bad.any():
            continue
        first = float(x[bad].flat[0])
        where = f" (index {tuple(int(i) for i in np.argwhere(bad)[0])})" if x.ndim else ""
        raise ValueError(f"evidence {name}: {int(bad.sum())} value(s) outside its range, "
                         f"the first {plain_number(first)}{where}; allowed: "
                         f"{_range_text(name)}")


def evidence_columns(evidence: Evidence, names: tuple[str, ...] = FEATURES) -> list[np.ndarray]:
    """The evidence as one float array per variable in ``names`` order (the paper's FEATURES
    unless a model has another feature set), broadcast together.

    Accepts a mapping (dict / DataFrame) with keys SVO, RA, RV, RD (and the set's extra ones),
    or an array whose last axis has length ``len(names)`` in that order.

    Raises:
        ValueError: a missing key, a wrong last axis, shapes that do not broadcast, a value
            outside :data:`EVIDENCE_RANGE` (see :func:`check_evidence`).
    """
    if isinstance(evidence, Mapping) or hasattr(evidence, "columns"):
        missing = [n for n in names if n not in evidence]  # type: ignore[operator]
        if missing:
            raise ValueError(f"evidence: missing variable(s) {missing}")
        cols = [np.asarray(evidence[n], dtype=np.float64) for n in names]  # type: ignore[index]
    else:
        arr = np.asarray(evidence, dtype=np.float64)
        if arr.ndim == 0 or arr.shape[-1] != len(names):
            raise ValueError(f"evidence: last axis must hold {names}, got shape {arr.shape}")
        cols = [arr[..., j] for j in range(len(names))]
    check_evidence(cols, names)
    try:
        return list(np.broadcast_arrays(*cols))
    except ValueError as exc:
        raise ValueError(f"evidence: shapes do not broadcast: {[c.shape for c in cols]}") from exc


def bin_indices(model: IntentModel, evidence: Evidence) -> np.ndarray:
    """Bins, shape (..., len(model.features)): outside the support -> edge bins, NaN -> -1
    (missing)."""
    cols = evidence_columns(evidence, model.features)
    out = []
    for name, x in zip(model.features, cols, strict=True):
        edges = model.variables[name].edges
        idx = np.searchsorted(edges[1:-1], x, side="right")
        out.append(np.where(np.isnan(x), -1, idx))
    return np.stack(out, axis=-1)


def log_likelihood_ratio(model: IntentModel, evidence: Evidence) -> np.ndarray:
    """sum_Y log P(b_Y | yielding) - log P(b_Y | passing), NaN evidence skipped."""
    cols = evidence_columns(evidence, model.features)
    total = np.zeros(cols[0].shape, dtype=np.float64)
    for j, (name, x) in enumerate(zip(model.features, cols, strict=True)):
        edges = model.variables[name].edges
        idx = np.searchsorted(edges[1:-1], x, side="right")
        term = model.log_ratio[j][idx]
        nan = np.isnan(x)
        if nan.any():
            term = np.where(nan, 0.0, term)
        total += term
    return total


def posterior_log_odds(model: IntentModel, evidence: Evidence) -> np.ndarray:
    """log P(yielding | E) - log P(passing | E) for each row (per frame, eq. 12-14)."""
    return model.prior_log_odds + log_likelihood_ratio(model, evidence)


def posterior_yield(model: IntentModel, evidence: Evidence) -> np.ndarray:
    """P(I = yielding | E) for each row of evidence (per frame, eq. 12-14)."""
    return expit(posterior_log_odds(model, evidence))
