"""Figures for a frames table (and optional per-vehicle series): what `intent plot` draws.

The per-vehicle series table has one row per (case_id, frame) with columns
``ego_x, ego_v, ego_a, tv_x, tv_v, tv_a`` (longitudinal position m, speed m/s,
acceleration m/s^2) and optionally ``ego_y, tv_y`` (lateral position m).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.intent.frames_table import lane_change_frames
from socialdrive.intent.input_files import existing_file
from socialdrive.intent.model import IntentModel, fit_model
from socialdrive.intent.temporal import posterior_sequence
from socialdrive.studies.intention.plots import (
    plot_case_timeseries,
    plot_posterior_case,
    plot_space_time,
    plot_svo_density,
)

SERIES_REQUIRED = ("case_id", "frame", "ego_x", "ego_v", "ego_a", "tv_x", "tv_v", "tv_a")
#: Every file :func:`plot_all` may write into its output folder.
PLOT_FILES: tuple[str, ...] = ("svo_density.png", *(
    f"{what}_{kind}.png" for what in ("posterior", "timeseries", "spacetime")
    for kind in ("yielding", "passing")))


def read_series(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a per-vehicle series CSV; ValueError on a missing file or column."""
    p = existing_file(path, "series")
    df = pd.read_csv(p)
    missing = [c for c in SERIES_REQUIRED if c not in df.columns]
    if missing:
        raise ValueError(f"{p}: missing column(s) {missing}; need {list(SERIES_REQUIRED)}")
    return df.sort_values(["case_id", "frame"]).reset_index(drop=True)


def pick_cases(frames: pd.DataFrame, yield_case: str | None = None,
               pass_case: str | None = None) -> dict[str, object]:
    """One yielding and one passing case id: the given ones or the first of each class."""
    per_case = frames.groupby("case_id", sort=False)["label"].first()
    out: dict[str, object] = {}
    for name, want, label in (("yielding", yield_case, 1), ("passing", pass_case, 0)):
        if want is not None:
            matches = [c for c in per_case.index if str(c) == str(want)]
            if not matches:
                raise ValueError(f"case {want!r} not in the frames table")
            out[name] = matches[0]
        elif (per_case == label).any():
            out[name] = per_case.index[per_case == label][0]
    return out


def _vehicle(g: pd.DataFrame, prefix: str) -> dict[str, object]:
    keys = ("x", "v", "a", "y")
    return {k: g[f"{prefix}_{k}"].to_numpy() for k in keys if f"{prefix}_{k}" in g.columns}


def plot_all(frames: pd.DataFrame, out_dir: str | os.PathLike[str],
             series: pd.DataFrame | None = None, model: IntentModel | None = None,
             yield_case: str | None = None, pass_case: str | None = None) -> list[Path]:
    """Write svo_density.png and, per chosen case, posterior / timeseries / spacetime PNGs."""
    out = Path(out_dir)
    if model is None:
        model = fit_model(frames, frames["label"])
    written = [plot_svo_density(frames, out / "svo_density.png", model)]
    lc = lane_change_frames(frames)
    for kind, case in pick_cases(frames, yield_case, pass_case).items():
        g = frames[frames["case_id"] == case]
        p_frame = posterior_sequence(model, g, "frame")
        p_filter = posterior_sequence(model, g, "filter")
        written.append(plot_posterior_case(
            g["frame"], p_frame, p_filter, int(g["label"].iloc[0]), float(lc.loc[case]),
            out / f"posterior_{kind}.png", f"P(yield), {kind} case {case}"))
        if series is None:
            continue
        s = series[series["case_id"].astype(str) == str(case)]
        if s.empty:
            plain = case.item() if isinstance(case, np.generic) else case
            raise ValueError(f"series table has no rows for case {plain!r}")
        merged = s.merge(g[["frame", "SVO"]], on="frame", how="left")
        ego, tv = _vehicle(merged, "ego"), _vehicle(merged, "tv")
        written.append(plot_case_timeseries(
            merged["frame"], ego, tv, merged["SVO"], float(lc.loc[case]),
            out / f"timeseries_{kind}.png", f"state evolution, {kind} case {case}"))
        written.append(plot_space_time(
            merged["frame"], ego, tv, float(lc.loc[case]), out / f"spacetime_{kind}.png",
            f"space-time, {kind} case {case}"))
    return written
