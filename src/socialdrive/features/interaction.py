"""Interaction features between the AV (lane changer, ego) and the TV (conflicting vehicle).

These are the evidence nodes of the Bayesian network (paper Section IV-B): SVO, RA, RV, RD.
They are computed deterministically from the top layer of the paper's network, PA (AV's
longitudinal position, speed, acceleration) and PT (the same for the TV).

Sign convention: every relative quantity is **AV minus TV**.

* ``RD = av_x - tv_x`` (m): RD > 0 means the AV is ahead of the TV (the usual yielding
  geometry: the TV is behind and left of the AV before the lane change, paper Sec. III).
* ``RV = av_v - tv_v`` (m/s): RV > 0 means the AV is faster, i.e. the gap RD grows.
* ``RA = av_a - tv_a`` (m/s^2): RA > 0 means the AV accelerates more than the TV.
* ``SVO`` (deg, [0, 90]): the TV's SVO angle from both vehicles' displacements, see
  :func:`socialdrive.features.svo.svo_angle`.

Two forms share one definition:

* :func:`interaction_features` for whole 1-D trajectories (NGSIM pipeline),
* :func:`step_features` for one step of many vehicles at once (simulator hot path).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from socialdrive.features.svo import svo_angle

#: Names of the evidence variables, in the order used throughout the package.
FEATURES: tuple[str, ...] = ("SVO", "RA", "RV", "RD")
#: Physical range of each evidence variable: the SVO angle is limited to [0, 90] degrees
#: (eq. 2, :mod:`socialdrive.features.svo`); RA, RV, RD may be any finite number.
EVIDENCE_RANGE: dict[str, tuple[float, float]] = {
    "SVO": (0.0, 90.0), "RA": (-np.inf, np.inf), "RV": (-np.inf, np.inf),
    "RD": (-np.inf, np.inf), "RES": (-np.inf, np.inf)}
#: (RES: the extension of :mod:`socialdrive.features.residual`, not one of the paper's FEATURES)
EVIDENCE_UNITS: dict[str, str] = {"SVO": "deg", "RA": "m/s^2", "RV": "m/s", "RD": "m",
                                  "RES": "m/s^2"}


def _displacements(x: np.ndarray) -> np.ndarray:
    """Per-frame displacement: backward difference, forward difference at frame 0.

    Frame t >= 1 uses ``x[t] - x[t-1]``, the displacement over the sample interval that ends
    at t (causal: available online at t, as in the simulator's step form).  Frame 0 has no
    predecessor and uses the forward difference ``x[1] - x[0]``, so it repeats frame 1's
    value.  A single frame has no displacement at all: 0 (which gives SVO = 45 deg).
    """
    if x.size < 2:
        return np.zeros_like(x)
    d = np.empty_like(x)
    d[1:] = np.diff(x)
    d[0] = d[1]
    return d


def interaction_features(
    av_x: ArrayLike,
    av_v: ArrayLike,
    av_a: ArrayLike,
    tv_x: ArrayLike,
    tv_v: ArrayLike,
    tv_a: ArrayLike,
) -> dict[str, np.ndarray]:
    """Per-frame evidence SVO, RA, RV, RD over one interaction.

    Args:
        av_x, av_v, av_a: AV longitudinal position (m), speed (m/s), acceleration (m/s^2),
            1-D over consecutive frames 0.1 s apart.
        tv_x, tv_v, tv_a: the same for the TV, same length.

    Returns:
        ``{"SVO", "RA", "RV", "RD"}`` -> float arrays of the input's length.  SVO at frame 0
        uses the forward difference (see :func:`_displacements`).

    Raises:
        ValueError: an input is not 1-D or the lengths differ.
    """
    arrays = {
        name: np.asarray(a, dtype=np.float64)
        for name, a in (
            ("av_x", av_x), ("av_v", av_v), ("av_a", av_a),
            ("tv_x", tv_x), ("tv_v", tv_v), ("tv_a", tv_a),
        )
    }
    for name, a in arrays.items():
        if a.ndim != 1:
            raise ValueError(f"interaction_features: {name} must be 1-D, got shape {a.shape}")
    lengths = {name: a.shape[0] for name, a in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"interaction_features: inputs differ in length: {lengths}")
    d_av = _displacements(arrays["av_x"])
    d_tv = _displacements(arrays["tv_x"])
    return {
        "SVO": svo_angle(d_tv, d_av),
        "RA": arrays["av_a"] - arrays["tv_a"],
        "RV": arrays["av_v"] - arrays["tv_v"],
        "RD": arrays["av_x"] - arrays["tv_x"],
    }


def step_features(
    av_x_prev: ArrayLike,
    av_x: ArrayLike,
    tv_x_prev: ArrayLike,
    tv_x: ArrayLike,
    av_v: ArrayLike,
    tv_v: ArrayLike,
    av_a: ArrayLike,
    tv_a: ArrayLike,
) -> dict[str, np.ndarray]:
    """Evidence for one time step, for any batch shape (numpy broadcasting).

    ``SVO = svo_angle(tv_x - tv_x_prev, av_x - av_x_prev)``; RA, RV, RD as in
    :func:`interaction_features` (AV minus TV, at the current step).  Equals
    :func:`interaction_features` at every frame t >= 1 when fed frame t-1 as ``*_prev``.

    Returns:
        ``{"SVO", "RA", "RV", "RD"}`` -> float arrays of the broadcast shape of all inputs.

    Raises:
        ValueError: the inputs do not broadcast together.
    """
    a = [np.asarray(v, dtype=np.float64) for v in
         (av_x_prev, av_x, tv_x_prev, tv_x, av_v, tv_v, av_a, tv_a)]
    try:
        shape = np.broadcast_shapes(*(v.shape for v in a))
    except ValueError as exc:
        raise ValueError(f"step_features: inputs do not broadcast: {exc}") from exc
    avxp, avx, tvxp, tvx, avv, tvv, ava, tva = a
    out = {
        "SVO": svo_angle(tvx - tvxp, avx - avxp),
        "RA": ava - tva,
        "RV": avv - tvv,
        "RD": avx - tvx,
    }
    return {k: np.broadcast_to(v, shape).copy() if v.shape != shape else v
            for k, v in out.items()}
