"""Posterior over the frames of one interaction: per frame (paper) or filtered.

``mode="frame"`` is the paper's use: every frame's posterior starts from the base prior P(I).

``mode="filter"`` feeds each frame's posterior forward as the next frame's prior.  Done
naively (``P_t(I) = P(I | E_1..E_t)`` with the product of all frame likelihoods), it treats the
frames as independent given I.  They are not: at 0.1 s spacing SVO, RA, RV, RD barely change
between frames, so the naive product counts the same evidence ~10 times a second and drives
the posterior to 0 or 1 within a second, after which it cannot recover when the TV changes
its mind.  Three guards, in log-odds ``m`` (L0 = base prior log-odds, l_t = frame t's
log-likelihood ratio, :func:`socialdrive.intent.posterior.log_likelihood_ratio`)::

    prior_t = L0 + forget * (m_{t-1} - L0)        forgetting toward the base prior
    m_t     = clip(prior_t + temper * l_t, logit(eps), logit(1 - eps))
    m_{-1}  = L0

* ``temper`` (likelihood exponent, default 0.1): each frame counts as a tenth of an
  independent observation (about one independent observation per second of data);
* ``forget`` (default 0.9): the memory decays with a time constant of 1 / (1 - forget) =
  10 frames = 1 s, so the filter tracks a changing intention;
* ``eps`` (default 1e-3): the running posterior stays in [eps, 1 - eps].

On constant evidence ``m`` converges to ``L0 + temper / (1 - forget) * l``; with the defaults
``temper = 1 - forget`` this is exactly the per-frame posterior, so the filter smooths
frame-to-frame noise but never ends up more confident than one frame of the same evidence.
``forget = temper = 1, eps -> 0`` is the naive recursive Bayes filter.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.special import expit, logit

from socialdrive.intent.model import IntentModel
from socialdrive.intent.posterior import Evidence, log_likelihood_ratio

DEFAULT_TEMPER = 0.1
DEFAULT_FORGET = 0.9
DEFAULT_EPS = 1e-3


def filter_log_odds(llr: np.ndarray, prior_log_odds: float, temper: float = DEFAULT_TEMPER,
                    forget: float = DEFAULT_FORGET, eps: float = DEFAULT_EPS) -> np.ndarray:
    """The recursion of the module docstring over axis 0 of ``llr`` (frames, then any batch)."""
    if not 0.0 < temper <= 1.0:
        raise ValueError(f"temper must be in (0, 1], got {temper}")
    if not 0.0 <= forget <= 1.0:
        raise ValueError(f"forget must be in [0, 1], got {forget}")
    if not 0.0 < eps < 0.5:
        raise ValueError(f"eps must be in (0, 0.5), got {eps}")
    lo, hi = float(logit(eps)), float(logit(1.0 - eps))
    out = np.empty_like(llr, dtype=np.float64)
    m = np.full(llr.shape[1:], prior_log_odds, dtype=np.float64)
    for t in range(llr.shape[0]):
        m = prior_log_odds + forget * (m - prior_log_odds) + temper * llr[t]
        m = np.clip(m, lo, hi)
        out[t] = m
    return out


def posterior_sequence(model: IntentModel, features: Evidence,
                       mode: Literal["frame", "filter"] = "frame", *,
                       temper: float = DEFAULT_TEMPER, forget: float = DEFAULT_FORGET,
                       eps: float = DEFAULT_EPS) -> np.ndarray:
    """P(yielding) at each frame of one interaction.

    Args:
        model: the fitted network.
        features: SVO, RA, RV, RD per frame in time order (mapping of 1-D arrays, DataFrame,
            or array of shape (T, 4)); a trailing batch axis (T, B) is allowed for mappings.
        mode: "frame" (paper, independent per frame) or "filter" (see module docstring).
        temper, forget, eps: the filter's guards (ignored in "frame" mode).

    Returns:
        Array of shape (T,) (or (T, B)).
    """
    llr = log_likelihood_ratio(model, features)
    if mode == "frame":
        return expit(model.prior_log_odds + llr)
    if mode == "filter":
        return expit(filter_log_odds(llr, model.prior_log_odds, temper, forget, eps))
    raise ValueError(f"mode must be 'frame' or 'filter', got {mode!r}")
