"""Per-frame interaction features of every case: SVO, RA, RV, RD (paper Section IV-B).

One row per frame from initiation to completion (61 rows per case), in the columns of
:data:`socialdrive.features.frames.FRAME_COLUMNS`.  The features are the registered ones
(:mod:`socialdrive.features.evidence`, the definitions the simulator shares), each one's
``trajectory`` on the case's recorded series (`case_recording`): the longitudinal ``y`` (m),
speed ``v`` (m/s) and acceleration ``a`` (m/s^2) of the ego (``av_*``, the lane changer) and
of the conflicting vehicle (``tv_*``).  Units: SVO in degrees, RA in m/s^2, RV in m/s, RD in
m (all AV minus TV).

With ``feature_set="paper+res"`` the rows also carry RES (:mod:`socialdrive.features.residual`):
the TV's acceleration minus the IDM acceleration toward its own leader, the vehicle in its
``Preceding`` column at that frame (the ego once it is in the TV's lane), free road where
``Preceding`` is 0 (`tv_leader`).  Where that leader is absent from the file at the frame,
RES is NaN (not observed: the intention model marginalises the node out).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from socialdrive.features.evidence import (
    LEADER_SERIES,
    RECORDED_SERIES,
    recorded_keys_of,
    trajectory_values,
)
from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, feature_names
from socialdrive.features.frames import FRAME_COLUMNS
from socialdrive.ngsim.store import TrajectoryStore


def tv_leader(store: TrajectoryStore, tv: slice) -> dict[str, np.ndarray]:
    """The TV's lane leader over its store rows ``tv`` (one vehicle, consecutive frames), as
    `features.evidence.LEADER_SERIES`: the vehicle in its ``Preceding`` column at the frame,
    NaN gap and speed where that vehicle is absent from the file at the frame."""
    rec = int(store["recording"][tv.start])
    lead, frames = store["preceding"][tv], store["frame"][tv]
    y, v = store["y"], store["v"]
    has = lead != 0
    gap = np.full(lead.shape, np.nan)
    lead_v = np.full(lead.shape, np.nan)
    for j in np.flatnonzero(has):
        r = store.row(rec, int(lead[j]), int(frames[j]))
        if r is not None:
            gap[j], lead_v[j] = y[r] - y[tv.start + j], v[r]
    return dict(zip(LEADER_SERIES, (has, gap, lead_v), strict=True))


def case_recording(store: TrajectoryStore, ego: slice, tv: slice,
                   keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The recorded series `keys` (`features.evidence.RECORDED_SERIES`) of one case: the
    longitudinal ``y``, ``v`` and ``a`` of the ego (``av_*``) and the TV, and the TV's lane
    leader (`tv_leader`) when asked for."""
    unknown = [k for k in keys if k not in RECORDED_SERIES]
    if unknown:
        raise ValueError(f"the NGSIM store records no series {unknown}; it has "
                         f"{list(RECORDED_SERIES)}")
    out = {f"{role}_{k}": store[col][rows] for role, rows in (("av", ego), ("tv", tv))
           for k, col in (("x", "y"), ("v", "v"), ("a", "a")) if f"{role}_{k}" in keys}
    if any(k in LEADER_SERIES for k in keys):
        out.update(tv_leader(store, tv))
    return out


def case_frames(store: TrajectoryStore, cases: pd.DataFrame,
                feature_set: str = DEFAULT_FEATURE_SET) -> pd.DataFrame:
    """Feature rows of every case (``cases`` from :func:`~socialdrive.ngsim.cases.extract_cases`).

    Raises:
        ValueError: ``cases`` lacks the store-row columns, or a case's rows in the store
            are not the gap-free window of that case (a store/cases mismatch).
    """
    missing = {"ego_store_row", "tv_store_row"} - set(cases.columns)
    if missing:
        raise ValueError(f"cases table lacks {sorted(missing)}: pass extract_cases(...).cases")
    names = feature_names(feature_set, "feature_set")
    extra = names[len(feature_names(DEFAULT_FEATURE_SET)):]
    keys = recorded_keys_of(names)
    parts: list[pd.DataFrame] = []
    frame = store["frame"]
    for case in cases.itertuples(index=False):
        n = int(case.end_frame) - int(case.start_frame) + 1
        ego = slice(int(case.ego_store_row), int(case.ego_store_row) + n)
        tv = slice(int(case.tv_store_row), int(case.tv_store_row) + n)
        expected = np.arange(int(case.start_frame), int(case.end_frame) + 1)
        if not (np.array_equal(frame[ego], expected) and np.array_equal(frame[tv], expected)):
            raise ValueError(f"case {case.case_id}: store rows do not match frames "
                             f"{case.start_frame}..{case.end_frame}")
        feats = trajectory_values(names, case_recording(store, ego, tv, keys),
                                  f"case {case.case_id}")
        parts.append(pd.DataFrame({
            "case_id": np.full(n, case.case_id, dtype=np.int64), "frame": expected,
            "label": case.label, **{k: feats[k] for k in names}}))
    columns = [*FRAME_COLUMNS, *extra]
    if not parts:
        return pd.DataFrame({c: pd.Series(dtype="float64") for c in columns})
    return pd.concat(parts, ignore_index=True)[columns]
