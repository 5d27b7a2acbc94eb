"""Per-frame interaction features of every case: SVO, RA, RV, RD (paper Section IV-B).

One row per frame from initiation to completion (61 rows per case), in the columns of
:data:`socialdrive.features.frames.FRAME_COLUMNS`.  The features come
from the package's shared definition,
:func:`socialdrive.features.interaction.interaction_features`, fed the longitudinal ``y``
(m), speed ``v`` (m/s) and acceleration ``a`` (m/s^2) of the ego (``av_*``, the lane
changer) and of the conflicting vehicle (``tv_*``).  Units: SVO in degrees, RA in m/s^2,
RV in m/s, RD in m (all AV minus TV).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from socialdrive.features.frames import FRAME_COLUMNS
from socialdrive.features.interaction import FEATURES, interaction_features
from socialdrive.ngsim.store import TrajectoryStore


def case_frames(store: TrajectoryStore, cases: pd.DataFrame) -> pd.DataFrame:
    """Feature rows of every case (``cases`` from :func:`~socialdrive.ngsim.cases.extract_cases`).

    Raises:
        ValueError: ``cases`` lacks the store-row columns, or a case's rows in the store
            are not the gap-free window of that case (a store/cases mismatch).
    """
    missing = {"ego_store_row", "tv_store_row"} - set(cases.columns)
    if missing:
        raise ValueError(f"cases table lacks {sorted(missing)}: pass extract_cases(...).cases")
    parts: list[pd.DataFrame] = []
    frame, y, v, a = store["frame"], store["y"], store["v"], store["a"]
    for case in cases.itertuples(index=False):
        n = int(case.end_frame) - int(case.start_frame) + 1
        ego = slice(int(case.ego_store_row), int(case.ego_store_row) + n)
        tv = slice(int(case.tv_store_row), int(case.tv_store_row) + n)
        expected = np.arange(int(case.start_frame), int(case.end_frame) + 1)
        if not (np.array_equal(frame[ego], expected) and np.array_equal(frame[tv], expected)):
            raise ValueError(f"case {case.case_id}: store rows do not match frames "
                             f"{case.start_frame}..{case.end_frame}")
        feats = interaction_features(
            av_x=y[ego], av_v=v[ego], av_a=a[ego], tv_x=y[tv], tv_v=v[tv], tv_a=a[tv])
        parts.append(pd.DataFrame({
            "case_id": np.full(n, case.case_id, dtype=np.int64), "frame": expected,
            "label": case.label, **{k: feats[k] for k in FEATURES}}))
    if not parts:
        return pd.DataFrame({c: pd.Series(dtype="float64") for c in FRAME_COLUMNS})
    return pd.concat(parts, ignore_index=True)[list(FRAME_COLUMNS)]
