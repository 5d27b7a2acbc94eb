"""Per-vehicle series of each case, from NGSIM trajectories and the cases table.

Naming: in this package ``x`` is the longitudinal position (as in
:mod:`socialdrive.features.interaction`) and ``y`` the lateral one.  NGSIM names them the other
way round (``Local_Y`` longitudinal, ``Local_X`` lateral), so ``ego_x = y`` and
``ego_y = x`` of the NGSIM SI table.
"""

from __future__ import annotations

import os

import pandas as pd

from socialdrive.intent.input_files import existing_file

CASES_REQUIRED = ("case_id", "recording", "ego_id", "conflict_id", "start_frame", "end_frame")
TRAJ_REQUIRED = ("recording", "vehicle_id", "frame", "x", "y", "v", "a")
_RENAME = {"y": "x", "x": "y"}  # NGSIM (longitudinal y, lateral x) -> ours


def case_series(trajectories: pd.DataFrame, cases: pd.DataFrame) -> pd.DataFrame:
    """One row per (case_id, frame): ``ego_x, ego_v, ego_a, ego_y, tv_x, tv_v, tv_a, tv_y``.

    Args:
        trajectories: NGSIM SI rows (``recording, vehicle_id, frame, x, y, v, a``).
        cases: the cases table of ``socialdrive ngsim cases`` (``case_id, recording, ego_id,
            conflict_id, start_frame, end_frame``).

    Raises:
        ValueError: a missing column, or a case whose vehicles lack frames of its window.
    """
    for name, df, req in (("trajectories", trajectories, TRAJ_REQUIRED),
                          ("cases", cases, CASES_REQUIRED)):
        missing = [c for c in req if c not in df.columns]
        if missing:
            raise ValueError(f"{name}: missing column(s) {missing}")
    traj = trajectories[list(TRAJ_REQUIRED)].set_index(["recording", "vehicle_id", "frame"])
    parts = []
    for case in cases.itertuples(index=False):
        frames = range(int(case.start_frame), int(case.end_frame) + 1)
        part = {"case_id": case.case_id, "frame": list(frames)}
        for prefix, vid in (("ego", case.ego_id), ("tv", case.conflict_id)):
            idx = pd.MultiIndex.from_product([[case.recording], [vid], frames])
            rows = traj.reindex(idx)
            if rows.isna().any().any():
                raise ValueError(f"case {case.case_id}: vehicle {vid} lacks frames of "
                                 f"{case.start_frame}..{case.end_frame}")
            for src, dst in _RENAME.items():
                part[f"{prefix}_{dst}"] = rows[src].to_numpy()
            part[f"{prefix}_v"] = rows["v"].to_numpy()
            part[f"{prefix}_a"] = rows["a"].to_numpy()
        parts.append(pd.DataFrame(part))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def read_case_series(ngsim_path: str | os.PathLike[str],
                     cases_path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read an NGSIM file (with :func:`socialdrive.ngsim.reader.read_trajectories`) and a
    cases CSV, and return :func:`case_series`.

    Raises:
        ValueError: a missing file or column, or bad NGSIM input.
    """
    from socialdrive.ngsim.reader import read_trajectories

    cp = existing_file(cases_path, "cases")
    existing_file(ngsim_path, "NGSIM")
    cases = pd.read_csv(cp)
    traj = read_trajectories(ngsim_path, columns=("recording", "vehicle_id", "frame", "x", "y",
                                                  "v", "a"))
    try:
        return case_series(traj, cases)
    except ValueError as exc:
        raise ValueError(f"{cp}: {exc}") from exc
