"""Synthetic frames tables with a controllable class separation (tests and benchmarks).

Each case has a constant label, a per-case random offset per feature and AR(1) noise over
its frames (so frames of a case are correlated, as in real interactions).  The class means
differ by ``separation`` standard deviations of the total noise; ``separation = 0`` makes
the label independent of the features (any method should be near chance).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from socialdrive.features.frames import CASE_FRAMES
from socialdrive.features.interaction import FEATURES

#: Passing-class mean and total noise standard deviation per feature (rough NGSIM scales).
_BASE = {"SVO": (40.0, 8.0), "RA": (0.0, 0.8), "RV": (0.0, 2.0), "RD": (5.0, 6.0)}
#: Direction of the yielding shift per feature (yielding: higher SVO, AV pulls ahead).
_DIRECTION = {"SVO": 1.0, "RA": 1.0, "RV": 1.0, "RD": 1.0}


def synthetic_frames(n_cases: int = 20, frames_per_case: int = CASE_FRAMES, separation: float = 2.0,
                     seed: int = 0, ar: float = 0.9, case_share: float = 0.5) -> pd.DataFrame:
    """A validated-format frames table (case_id, frame, label, SVO, RA, RV, RD, lc_frame).

    Args:
        n_cases: number of cases, labels alternating yielding / passing.
        frames_per_case: frames per case (0.1 s apart); the lane-change point is the middle.
        separation: class mean difference in units of the noise standard deviation.
        seed: random seed.
        ar: AR(1) coefficient of the within-case noise.
        case_share: fraction of the noise variance that is a per-case constant offset.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for c in range(n_cases):
        label = int(c % 2 == 0)
        frames = np.arange(frames_per_case) + 1000 * c
        data = {"case_id": f"case{c:03d}", "frame": frames, "label": label,
                "lc_frame": frames[frames_per_case // 2]}
        for name in FEATURES:
            mu, sd = _BASE[name]
            offset = rng.normal(0.0, sd * np.sqrt(case_share))
            innov_sd = sd * np.sqrt((1 - case_share) * (1 - ar**2))
            noise = np.empty(frames_per_case)
            noise[0] = rng.normal(0.0, sd * np.sqrt(1 - case_share))
            for t in range(1, frames_per_case):
                noise[t] = ar * noise[t - 1] + rng.normal(0.0, innov_sd)
            data[name] = mu + label * separation * sd * _DIRECTION[name] + offset + noise
        if "SVO" in data:
            data["SVO"] = np.clip(data["SVO"], 0.0, 90.0)
        rows.append(pd.DataFrame(data))
    return pd.DataFrame(pd.concat(rows, ignore_index=True))
