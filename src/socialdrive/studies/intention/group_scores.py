"""Scores per group of test cases (e.g. simulator cases whose intention label agrees with
the outcome vs those where it does not): where a model is right and where it is not.

The groups come from a per-case table (``case_id`` plus the grouping column), such as the
cases CSV of `socialdrive intent record --cases` or of `socialdrive ngsim cases --out`.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from socialdrive.intent.frames_table import read_csv_checked
from socialdrive.studies.intention.crossval import METHODS
from socialdrive.studies.intention.metrics import accuracy, brier, roc_auc


def read_case_groups(path: str | os.PathLike[str], column: str) -> pd.Series:
    """``case_id`` (as text) -> the group value (as text) from a per-case CSV.

    Raises:
        ValueError: missing or unreadable file, no ``case_id`` or no ``column`` column,
            a case listed twice.
    """
    p = Path(path)
    df = read_csv_checked(p, "cases")
    for col in ("case_id", column):
        if col not in df.columns:
            raise ValueError(f"{p}: no column {col!r}; columns: {list(df.columns)}")
    ids = df["case_id"].astype(str)
    if ids.duplicated().any():
        raise ValueError(f"{p}: case_id {ids[ids.duplicated()].iloc[0]!r} listed twice")
    return pd.Series(df[column].astype(str).to_numpy(), index=ids, name=column)


def scores_by_group(predictions: pd.DataFrame, groups: pd.Series) -> pd.DataFrame:
    """One row per (group, method): cases, frames, accuracy, ROC AUC, Brier.

    Raises:
        ValueError: a predicted case has no group.
    """
    g = predictions["case_id"].astype(str).map(groups)
    if g.isna().any():
        missing = sorted(set(predictions["case_id"].astype(str)[g.isna()]))
        raise ValueError(f"{groups.name!r}: no group for case(s) {missing[:5]}")
    rows = []
    for value, part in predictions.groupby(g.to_numpy(), sort=True):
        y = part["label"].to_numpy()
        for m in METHODS:
            p = part[m].to_numpy()
            rows.append({"group": value, "method": m, "cases": part["case_id"].nunique(),
                         "frames": len(part), "accuracy": accuracy(y, p),
                         "auc": roc_auc(y, p), "brier": brier(y, p)})
    return pd.DataFrame(rows)


def group_table_markdown(table: pd.DataFrame, column: str) -> str:
    """The :func:`scores_by_group` table as markdown."""
    def f(x: float) -> str:
        return "n/a" if pd.isna(x) else f"{x:.3f}"

    lines = [f"| {column} | method | cases | frames | frame accuracy | ROC AUC | Brier |",
             "|---|---|---|---|---|---|---|"]
    for r in table.itertuples(index=False):
        lines.append(f"| {r.group} | `{r.method}` | {r.cases} | {r.frames} | {f(r.accuracy)} "
                     f"| {f(r.auc)} | {f(r.brier)} |")
    return "\n".join(lines)
