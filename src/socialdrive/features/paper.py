"""The paper's evidence (Section IV-B): SVO, RA, RV, RD of one AV-TV interaction.

They are computed deterministically from the top layer of the paper's network, PA (AV's
longitudinal position, speed, acceleration) and PT (the same for the TV).

Sign convention: every relative quantity is **AV minus TV**.

* ``RD = av_x - tv_x`` (m): RD > 0 means the AV is ahead of the TV (the usual yielding
  geometry: the TV is behind and left of the AV before the lane change, paper Sec. III).
* ``RV = av_v - tv_v`` (m/s): RV > 0 means the AV is faster, i.e. the gap RD grows.
* ``RA = av_a - tv_a`` (m/s^2): RA > 0 means the AV accelerates more than the TV.
* ``SVO`` (deg, [0, 90]): the TV's SVO angle from both vehicles' displacements, see
  :func:`socialdrive.features.svo.svo_angle`.  Over a recording, frame t >= 1 uses the
  displacement from frame t-1 to t (causal, as online), frame 0 the forward one
  (:func:`displacements`); online, ``x - x_prev`` of the last two simulation frames.
"""

from __future__ import annotations

import numpy as np

from socialdrive.features.evidence import EvidenceFeature, Series, State
from socialdrive.features.svo import svo_angle


def displacements(x: np.ndarray) -> np.ndarray:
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


def _svo_trajectory(r: Series) -> np.ndarray:
    return svo_angle(displacements(r["tv_x"]), displacements(r["av_x"]))


def _svo_step(s: State) -> np.ndarray:
    return svo_angle(s["tv_x"] - s["tv_x_prev"], s["av_x"] - s["av_x_prev"])


SVO = EvidenceFeature(
    "SVO", (0.0, 90.0), "deg", "the TV's social value orientation angle from both "
    "vehicles' displacements",
    ("av_x_prev", "av_x", "tv_x_prev", "tv_x"), _svo_trajectory, _svo_step, paper=True)
RA = EvidenceFeature(
    "RA", (-np.inf, np.inf), "m/s^2", "relative acceleration, AV minus TV",
    ("av_a", "tv_a"), lambda r: r["av_a"] - r["tv_a"], lambda s: s["av_a"] - s["tv_a"],
    paper=True)
RV = EvidenceFeature(
    "RV", (-np.inf, np.inf), "m/s", "relative speed, AV minus TV",
    ("av_v", "tv_v"), lambda r: r["av_v"] - r["tv_v"], lambda s: s["av_v"] - s["tv_v"],
    paper=True)
RD = EvidenceFeature(
    "RD", (-np.inf, np.inf), "m", "relative longitudinal distance, AV minus TV",
    ("av_x", "tv_x"), lambda r: r["av_x"] - r["tv_x"], lambda s: s["av_x"] - s["tv_x"],
    paper=True)
