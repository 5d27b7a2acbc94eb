"""PNG figures of the intention data (paper Fig. 7-11) from plain arrays / DataFrames.

* :func:`plot_svo_density`: SVO density per class with the fitted Gaussians (Fig. 11);
* :func:`plot_case_timeseries`: speed, acceleration, SVO and longitudinal position of the ego
  and the conflicting vehicle over one case, lane-change point marked (Fig. 8, 10);
* :func:`plot_space_time`: space-time trajectories of both vehicles, coloured by
  accelerating / decelerating / constant speed (Fig. 7, 9);
* :func:`plot_posterior_case`: P(yield) per frame and filtered over one case.

Vehicle series are mappings with keys ``x`` (longitudinal position, m), ``v`` (m/s), ``a``
(m/s^2) and optionally ``y`` (lateral position, m); nothing here reads files.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import ArrayLike
from scipy.stats import norm

from socialdrive.atomic import atomic_write
from socialdrive.intent.labels import CLASSES
from socialdrive.intent.model import IntentModel, fit_model

VehicleSeries = Mapping[str, ArrayLike]
#: |a| below this (m/s^2) counts as constant speed in the space-time colouring.
CONSTANT_SPEED_ACC = 0.2
_COLOURS = {"passing": "tab:red", "yielding": "tab:blue"}
_STATE_COLOURS = {"accelerating": "tab:green", "decelerating": "tab:red", "constant": "tab:gray"}


def _save(fig: Figure, out: str | os.PathLike[str]) -> Path:
    """Write the figure as PNG (matplotlib's object API: no pyplot, no global backend)."""
    return atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                      format="png"))


def plot_svo_density(frames: pd.DataFrame, out: str | os.PathLike[str],
                     model: IntentModel | None = None) -> Path:
    """SVO histogram (density) and fitted Gaussian per class, one panel each (Fig. 11).

    ``frames`` needs columns ``label`` (0/1) and ``SVO``.  The model's bin edges are drawn as
    ticks; without a model one is fitted to ``frames``.
    """
    if model is None:
        model = fit_model(frames, frames["label"])
    var = model.variables["SVO"]
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 2, sharey=True)
    grid = np.linspace(0.0, 90.0, 361)
    for ax, (idx, cls) in zip(axes, ((0, "passing"), (1, "yielding")), strict=True):
        vals = frames.loc[frames["label"] == idx, "SVO"].to_numpy()
        g = var.gaussian[cls]
        ax.hist(vals, bins=np.arange(0, 91, 3), density=True, alpha=0.45,
                color=_COLOURS[cls], label=f"{cls} frames (n={len(vals)})")
        ax.plot(grid, norm.pdf(grid, g.mu, g.sigma), color=_COLOURS[cls], lw=2,
                label=f"N({g.mu:.1f}, {g.sigma:.1f}$^2$)")
        for e in var.edges:
            ax.axvline(e, color="k", lw=0.5, alpha=0.3)
        ax.set_title(f"SVO angle, {cls}")
        ax.set_xlabel("SVO angle (deg)")
        ax.set_xlim(0, 90)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("density")
    fig.suptitle("SVO density per intention (thin lines: BN bin edges)")
    return _save(fig, out)


def plot_case_timeseries(frame: ArrayLike, ego: VehicleSeries, tv: VehicleSeries,
                         svo: ArrayLike, lc_frame: float, out: str | os.PathLike[str],
                         title: str = "") -> Path:
    """Speed, acceleration, SVO, longitudinal position over a case (Fig. 8, 10)."""
    f = np.asarray(frame, dtype=np.float64)
    fig = Figure(figsize=(10, 6.5))
    axes = fig.subplots(2, 2, sharex=True)
    panels = [("v", "speed (m/s)"), ("a", "acceleration (m/s$^2$)"), (None, "TV SVO angle (deg)"),
              ("x", "longitudinal position (m)")]
    for ax, (key, ylabel) in zip(axes.ravel(), panels, strict=True):
        if key is None:
            ax.plot(f, np.asarray(svo, dtype=np.float64), color="tab:purple", label="SVO (TV)")
            ax.set_ylim(-2, 92)
        else:
            ax.plot(f, np.asarray(ego[key], dtype=np.float64), color="tab:orange", label="ego")
            ax.plot(f, np.asarray(tv[key], dtype=np.float64), color="tab:blue",
                    label="conflicting")
        ax.axvline(lc_frame, color="k", ls="--", lw=1, label="lane-change point")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frame (0.1 s)")
    fig.suptitle(title or "state evolution")
    fig.tight_layout()
    return _save(fig, out)


def _motion_state(a: np.ndarray) -> np.ndarray:
    return np.where(a > CONSTANT_SPEED_ACC, "accelerating",
                    np.where(a < -CONSTANT_SPEED_ACC, "decelerating", "constant"))


def plot_space_time(frame: ArrayLike, ego: VehicleSeries, tv: VehicleSeries, lc_frame: float,
                    out: str | os.PathLike[str], title: str = "") -> Path:
    """Space-time trajectories (Fig. 7, 9), points coloured by motion state.

    3-D (time, lateral, longitudinal) when both series have ``y``; otherwise time against
    longitudinal position.
    """
    f = np.asarray(frame, dtype=np.float64)
    three_d = "y" in ego and "y" in tv
    fig = Figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d") if three_d else fig.add_subplot()
    for series, name, marker in ((ego, "ego", "o"), (tv, "conflicting", "^")):
        x = np.asarray(series["x"], dtype=np.float64)
        state = _motion_state(np.asarray(series["a"], dtype=np.float64))
        if three_d:
            ax.plot(f, np.asarray(series["y"], dtype=np.float64), x, color="k", lw=0.4)
        else:
            ax.plot(f, x, color="k", lw=0.4)
        for st, colour in _STATE_COLOURS.items():
            m = state == st
            if not m.any():
                continue
            label = f"{name}: {st}"
            if three_d:
                y = np.asarray(series["y"], dtype=np.float64)
                ax.scatter(f[m], y[m], x[m], c=colour, marker=marker, s=10, label=label)
            else:
                ax.scatter(f[m], x[m], c=colour, marker=marker, s=10, label=label)
        lc = int(np.argmin(np.abs(f - lc_frame)))
        if three_d:
            ax.scatter([f[lc]], [np.asarray(series["y"])[lc]], [x[lc]], c="k", marker="x", s=60)
        else:
            ax.scatter([f[lc]], [x[lc]], c="k", marker="x", s=60)
    ax.set_xlabel("frame (0.1 s)")
    if three_d:
        ax.set_ylabel("lateral position (m)")
        ax.set_zlabel("longitudinal position (m)")
        ax.view_init(elev=25, azim=-120)  # shows the lateral move and the longitudinal order
    else:
        ax.set_ylabel("longitudinal position (m)")
        ax.axvline(lc_frame, color="k", ls="--", lw=1)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title((title or "space-time trajectories") + " (x: lane-change point)")
    return _save(fig, out)


def plot_posterior_case(frame: ArrayLike, p_frame: ArrayLike, p_filter: ArrayLike,
                        label: int, lc_frame: float, out: str | os.PathLike[str],
                        title: str = "") -> Path:
    """P(yield) per frame and filtered over one case, with the true label and the LC point."""
    f = np.asarray(frame, dtype=np.float64)
    fig = Figure(figsize=(8, 3.5))
    ax = fig.subplots()
    ax.plot(f, np.asarray(p_frame), label="per frame (paper)", color="tab:gray")
    ax.plot(f, np.asarray(p_filter), label="filtered", color="tab:blue", lw=2)
    ax.axhline(0.5, color="k", lw=0.5)
    ax.axvline(lc_frame, color="k", ls="--", lw=1, label="lane-change point")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("frame (0.1 s)")
    ax.set_ylabel("P(yielding)")
    ax.set_title(title or f"posterior, true intention: {CLASSES[int(label)]}")
    ax.legend(fontsize=8)
    return _save(fig, out)
