"""Interaction features between the AV (lane changer, ego) and the TV (conflicting vehicle).

The paper's evidence nodes SVO, RA, RV, RD (Section IV-B; defined in
:mod:`socialdrive.features.paper`, registered in :mod:`socialdrive.features.registry`) in the
two forms the package uses:

* :func:`interaction_features` for whole 1-D trajectories (NGSIM pipeline, recorders),
* :func:`step_features` for one step of many vehicles at once (simulator hot path).

Both run the registered features' ``trajectory`` / ``step`` functions
(:func:`~socialdrive.features.evidence.trajectory_values`,
:func:`~socialdrive.features.evidence.step_values`); any feature set's evidence goes the same
way.  Sign convention: every relative quantity is **AV minus TV**.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from socialdrive.features.evidence import step_values, trajectory_values
from socialdrive.features.registry import EVIDENCE_RANGE, EVIDENCE_UNITS, FEATURES

__all__ = ["EVIDENCE_RANGE", "EVIDENCE_UNITS", "FEATURES", "interaction_features",
           "step_features"]

#: the step_features arguments, in order: the interaction-state keys of the paper's features
STEP_KEYS = ("av_x_prev", "av_x", "tv_x_prev", "tv_x", "av_v", "tv_v", "av_a", "tv_a")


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
        uses the forward difference (:func:`socialdrive.features.paper.displacements`).

    Raises:
        ValueError: an input is not 1-D or the lengths differ.
    """
    series = {"av_x": av_x, "av_v": av_v, "av_a": av_a, "tv_x": tv_x, "tv_v": tv_v,
              "tv_a": tv_a}
    return trajectory_values(FEATURES, series, "interaction_features")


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
    state = dict(zip(STEP_KEYS, (av_x_prev, av_x, tv_x_prev, tv_x, av_v, tv_v, av_a, tv_a),
                     strict=True))
    return step_values(FEATURES, state, "step_features")
