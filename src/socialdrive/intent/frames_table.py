"""The frames table: one row per frame of a labelled lane-change interaction.

Columns (the contract with the NGSIM pipeline, ``socialdrive ngsim cases ... --frames``, written
once in :mod:`socialdrive.features.frames`):

* ``case_id``: interaction id (cross-validation splits by it);
* ``frame``: frame number (0.1 s steps), ordering the rows of a case;
* ``label``: 1 / "yielding" or 0 / "passing", constant within a case;
* ``SVO``, ``RA``, ``RV``, ``RD``: evidence, see :mod:`socialdrive.features.interaction`.

Optional: the evidence beyond the paper's, every registered feature of
:func:`socialdrive.features.feature_sets.extra_features` (``RES``), needed by the feature set ``paper+res``; there an empty / NaN value means not
observed (an NGSIM leader absent from the file), an infinite or non-numeric one is refused.

Optional: ``lc_frame``, the lane-change point of the case (in ``frame`` units).  Without it the
lane-change point is the middle of the case's frame range, which is where the paper puts it
(Sec. V-B: from 30 frames before to 30 frames after the lane-change point).  Extra columns are
kept and ignored.
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from socialdrive.features.feature_sets import extra_features, feature_names
from socialdrive.features.frames import FRAME_COLUMNS, LC_COLUMN
from socialdrive.features.interaction import EVIDENCE_RANGE, FEATURES
from socialdrive.intent.input_files import existing_file
from socialdrive.intent.labels import parse_labels
from socialdrive.text import plain_number


def validate_frames(df: pd.DataFrame, source: str = "<frames>") -> pd.DataFrame:
    """Check the columns and values; return a copy sorted by (case_id, frame), label as 0/1.

    Raises:
        ValueError: a missing column, an empty table, non-numeric or non-finite evidence, an
            SVO outside [0, 90] degrees, bad labels, a label that changes within a case, a duplicated (case_id, frame).
    """
    missing = [c for c in FRAME_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{source}: missing column(s) {missing}; need {list(FRAME_COLUMNS)}")
    if len(df) == 0:
        raise ValueError(f"{source}: no rows")
    out = df.copy()
    for col in (*FEATURES, "frame"):
        vals = pd.to_numeric(out[col], errors="coerce")
        if vals.isna().any() or not np.isfinite(vals.to_numpy(dtype=np.float64)).all():
            bad = int((vals.isna() | ~np.isfinite(vals.fillna(0.0))).sum())
            raise ValueError(f"{source}: column {col!r} has {bad} non-numeric or non-finite "
                             f"value(s)")
        out[col] = vals.astype(np.float64)
    for col in (c for c in extra_features() if c in out.columns):  # NaN allowed: not observed
        vals = pd.to_numeric(out[col], errors="coerce")
        bad = (vals.isna() & out[col].notna()) | np.isinf(vals.fillna(0.0))
        if bad.any():
            raise ValueError(f"{source}: column {col!r} has {int(bad.sum())} non-numeric or "
                             f"infinite value(s) (empty = not observed)")
        out[col] = vals.astype(np.float64)
    lo, hi = EVIDENCE_RANGE["SVO"]
    outside = (out["SVO"] < lo) | (out["SVO"] > hi)
    if outside.any():
        first = out.loc[outside].iloc[0]
        raise ValueError(f"{source}: column 'SVO' has {int(outside.sum())} value(s) outside "
                         f"[{lo:g}, {hi:g}] degrees, the first {plain_number(first['SVO'])} "
                         f"(case {first['case_id']}, frame {plain_number(first['frame'])}); an "
                         f"SVO angle "
                         f"lies in [{lo:g}, {hi:g}] (eq. 2)")
    out["label"] = parse_labels(out["label"].to_numpy(), f"{source}: column 'label'")
    per_case = out.groupby("case_id")["label"].nunique()
    if (per_case > 1).any():
        raise ValueError(f"{source}: column 'label' changes within case(s) "
                         f"{per_case[per_case > 1].index.tolist()[:5]}")
    if out.duplicated(["case_id", "frame"]).any():
        raise ValueError(f"{source}: duplicated (case_id, frame) rows")
    return out.sort_values(["case_id", "frame"], kind="stable").reset_index(drop=True)


def require_features(df: pd.DataFrame, feature_set: str, source: str = "<frames>",
                     option: str = "--features") -> tuple[str, ...]:
    """The names of ``feature_set``; ValueError if ``df`` lacks one of their columns or has
    none of a column's values observed."""
    names = feature_names(feature_set, option)
    missing = [c for c in names if c not in df.columns]
    if missing:
        raise ValueError(f"{source}: {option} {feature_set} needs column(s) {missing}; record "
                         f"them with `socialdrive intent record --features {feature_set}`")
    empty = [c for c in names if df[c].isna().all()]
    if empty:
        raise ValueError(f"{source}: column(s) {empty} have no observed value")
    return names


def read_frames(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read and validate a frames CSV (see the module docstring).

    Raises:
        ValueError: missing or unreadable file, or any problem of :func:`validate_frames`.
    """
    return validate_frames(read_csv_checked(path, "frames"), str(path))


def read_csv_checked(path: str | os.PathLike[str], what: str) -> pd.DataFrame:
    """A CSV as a DataFrame; ValueError naming the file when it is missing or unreadable."""
    p = existing_file(path, what)
    try:
        return pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read as CSV: {exc}") from exc


def lane_change_frames(df: pd.DataFrame) -> pd.Series:
    """Lane-change point per case: ``lc_frame`` if given, else the middle of the frame range."""
    if LC_COLUMN in df.columns:
        return df.groupby("case_id")[LC_COLUMN].first().astype(np.float64)
    g = df.groupby("case_id")["frame"]
    return (g.min() + g.max()) / 2.0
