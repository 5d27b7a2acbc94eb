"""Scores of an evaluation split by group of cases and by the time before the lane change.

Where is the intention model right, and when?  :func:`split_scores` takes the per-frame
predictions of `socialdrive intent evaluate` (leave one case out or cross-domain) and scores
every method per cell of two splits:

* **group**: a per-case value, e.g. ``label_matches_outcome`` of the cases table of
  `socialdrive intent record --cases` (does the TV's hidden intention equal the NGSIM outcome
  rule?).  ``"all"`` pools every group.  The NGSIM cases have no such column: their label *is*
  the outcome rule (who is ahead at the window's end), so label = outcome by construction.
* **time bin**: the frame's time relative to its case's lane-change frame,
  ``t = (frame - lc_frame) * 0.1 s``, in :data:`TIME_BINS_S` (``[lo, hi)``, the last bin
  closed); ``"all"`` pools every frame.

Per cell: cases, frames, frame accuracy with its Wilson 95 % interval over the frames
(:func:`socialdrive.intervals.wilson`; the frames of a case are correlated, so this interval
is too narrow as a statement about new cases) and with a percentile bootstrap 95 % interval
that resamples *cases* (the honest one), ROC AUC with the same case bootstrap, and the Brier
score.  The bootstrap draws case weights (multinomial counts) once per cell and scores every
resample on the frames sorted once (:func:`weighted_auc`), so it costs O(resamples x frames).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from socialdrive.atomic import atomic_write
from socialdrive.features.frames import FRAME_DT_S
from socialdrive.intervals import wilson
from socialdrive.studies.intention.crossval import METHODS
from socialdrive.studies.intention.metrics import accuracy, brier, roc_auc

#: Time bins (s, relative to the lane-change frame): [lo, hi), the last one [lo, hi].
TIME_BINS_S: tuple[tuple[float, float], ...] = ((-3.0, -2.0), (-2.0, -1.0), (-1.0, 0.0),
                                                (0.0, 1.0), (1.0, 3.0))
#: Bootstrap resamples per cell, and how many are scored at once (memory: chunk x frames).
N_BOOT = 1000
_CHUNK = 50
#: The methods drawn in the PNG and shown in the markdown tables (the CSV has every method).
SHOWN_METHODS: tuple[str, ...] = ("bn_frame", "bn_filter", "logreg_frame")
SPLIT_COLUMNS: tuple[str, ...] = (
    "group", "time_bin", "t_lo_s", "t_hi_s", "method", "cases", "frames", "accuracy",
    "acc_wilson_lo", "acc_wilson_hi", "acc_boot_lo", "acc_boot_hi", "auc", "auc_boot_lo",
    "auc_boot_hi", "brier")


def bin_label(lo: float, hi: float) -> str:
    """``-3..-2 s`` style label of a time bin."""
    return f"{lo:+g}..{hi:+g} s"


def time_bin_index(rel_frames: np.ndarray, bins: Sequence[tuple[float, float]] = TIME_BINS_S,
                   dt: float = FRAME_DT_S) -> np.ndarray:
    """Index into ``bins`` of each frame offset from the lane change (frames); -1 outside.

    The edges are compared in frame units (``round(edge / dt)``), so a frame exactly on an
    edge goes to the bin that starts there (no floating-point 0.1 s steps)."""
    rel = np.asarray(rel_frames, dtype=np.float64)
    out = np.full(rel.shape, -1, dtype=np.int64)
    for i, (lo, hi) in enumerate(bins):
        flo, fhi = round(lo / dt), round(hi / dt)
        last = i == len(bins) - 1
        inside = (rel >= flo) & ((rel <= fhi) if last else (rel < fhi))
        out[inside & (out < 0)] = i
    return out


def weighted_auc(y: np.ndarray, p: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """ROC AUC (Mann-Whitney, ties counted one half) of rows weighted by ``weights``.

    ``weights`` has shape (B, n): one weighting of the n frames per row; all ones gives
    :func:`socialdrive.studies.intention.metrics.roc_auc`.  NaN where a row has no weight on a class.
    """
    yy = np.asarray(y) == 1
    order = np.argsort(p, kind="stable")
    ps, ys, w = np.asarray(p)[order], yy[order], np.asarray(weights, dtype=np.float64)[:, order]
    starts = np.flatnonzero(np.r_[True, ps[1:] != ps[:-1]])  # first row of each tied value
    pos = np.add.reduceat(np.where(ys, w, 0.0), starts, axis=1)
    neg = np.add.reduceat(np.where(ys, 0.0, w), starts, axis=1)
    below = np.cumsum(neg, axis=1) - neg
    num = (pos * (below + 0.5 * neg)).sum(axis=1)
    den = pos.sum(axis=1) * neg.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def case_bootstrap(y: np.ndarray, p: np.ndarray, case_index: np.ndarray, n_cases: int,
                   n_boot: int = N_BOOT, seed: int = 0) -> tuple[tuple[float, float],
                                                                  tuple[float, float]]:
    """Percentile 95 % intervals of frame accuracy and ROC AUC, resampling cases.

    ``case_index``: per frame, its case's index in 0..n_cases-1.  A resample draws n_cases
    cases with replacement; a frame's weight is how often its case was drawn."""
    rng = np.random.default_rng(seed)
    correct = ((np.asarray(p) > 0.5) == (np.asarray(y) == 1)).astype(np.float64)
    accs, aucs = [], []
    for start in range(0, n_boot, _CHUNK):
        b = min(_CHUNK, n_boot - start)
        counts = np.stack([np.bincount(rng.integers(0, n_cases, n_cases), minlength=n_cases)
                           for _ in range(b)]).astype(np.float64)
        w = counts[:, case_index]
        accs.append((w * correct).sum(axis=1) / w.sum(axis=1))
        aucs.append(weighted_auc(y, p, w))
    acc, auc = np.concatenate(accs), np.concatenate(aucs)

    def pct(x: np.ndarray) -> tuple[float, float]:
        x = x[np.isfinite(x)]
        if x.size == 0:
            return float("nan"), float("nan")
        lo, hi = np.quantile(x, [0.025, 0.975])
        return float(lo), float(hi)

    return pct(acc), pct(auc)


def _cell(part: pd.DataFrame, method: str, n_boot: int, seed: int) -> dict[str, float]:
    y, p = part["label"].to_numpy(), part[method].to_numpy()
    codes, uniques = pd.factorize(part["case_id"])
    correct = int(((p > 0.5) == (y == 1)).sum())
    (alo, ahi), (ulo, uhi) = case_bootstrap(y, p, codes, len(uniques), n_boot, seed)
    wlo, whi = wilson(correct, len(part))
    return {"cases": len(uniques), "frames": len(part), "accuracy": accuracy(y, p),
            "acc_wilson_lo": wlo, "acc_wilson_hi": whi, "acc_boot_lo": alo, "acc_boot_hi": ahi,
            "auc": roc_auc(y, p), "auc_boot_lo": ulo, "auc_boot_hi": uhi, "brier": brier(y, p)}


def split_scores(predictions: pd.DataFrame, lc_frames: pd.Series,
                 groups: pd.Series | None = None,
                 bins: Sequence[tuple[float, float]] = TIME_BINS_S,
                 methods: Sequence[str] | None = None, n_boot: int = N_BOOT,
                 seed: int = 0) -> pd.DataFrame:
    """One row per (group, time bin, method), :data:`SPLIT_COLUMNS`.

    Args:
        predictions: ``case_id, frame, label`` and one P(yielding) column per method.
        lc_frames: lane-change frame per case_id
            (:func:`socialdrive.intent.frames_table.lane_change_frames`).
        groups: case_id (as text) -> group value (as text), e.g. from
            :func:`socialdrive.studies.intention.group_scores.read_case_groups`; None: only ``"all"``.

    Raises:
        ValueError: a predicted case without a lane-change frame or without a group.
    """
    methods = list(methods or METHODS)
    lc = predictions["case_id"].map(lc_frames)
    if lc.isna().any():
        raise ValueError("split_scores: no lane-change frame for case(s) "
                         f"{sorted(set(predictions['case_id'][lc.isna()]))[:5]}")
    tb = time_bin_index(predictions["frame"].to_numpy() - lc.to_numpy(), bins)
    group_cols = [("all", np.ones(len(predictions), dtype=bool))]
    if groups is not None:
        g = predictions["case_id"].astype(str).map(groups)
        if g.isna().any():
            missing = sorted(set(predictions["case_id"].astype(str)[g.isna()]))
            raise ValueError(f"{groups.name!r}: no group for case(s) {missing[:5]}")
        group_cols += [(str(v), (g == v).to_numpy()) for v in sorted(g.unique())]
    bin_cols = [("all", float("nan"), float("nan"), np.ones(len(predictions), dtype=bool))]
    bin_cols += [(bin_label(lo, hi), lo, hi, tb == i) for i, (lo, hi) in enumerate(bins)]
    rows = []
    for gname, gmask in group_cols:
        for bname, lo, hi, bmask in bin_cols:
            part = predictions[gmask & bmask]
            if len(part) == 0:
                continue
            for m in methods:
                rows.append({"group": gname, "time_bin": bname, "t_lo_s": lo, "t_hi_s": hi,
                             "method": m, **_cell(part, m, n_boot, seed)})
    return pd.DataFrame(rows, columns=list(SPLIT_COLUMNS))


def _f(x: float) -> str:
    return "n/a" if pd.isna(x) else f"{x:.3f}"


def split_markdown(table: pd.DataFrame, group_name: str,
                   methods: Sequence[str] = SHOWN_METHODS) -> str:
    """Two markdown tables: per group over all frames (every method), and per group and
    time bin (the :data:`SHOWN_METHODS`)."""
    head = (f"| {group_name} | time | method | cases | frames | frame accuracy [Wilson 95 %] "
            "[case bootstrap 95 %] | ROC AUC [case bootstrap 95 %] | Brier |")
    sep = "|---|---|---|---|---|---|---|---|"

    def line(r) -> str:
        return (f"| {r.group} | {r.time_bin} | `{r.method}` | {r.cases} | {r.frames} "
                f"| {_f(r.accuracy)} [{_f(r.acc_wilson_lo)}, {_f(r.acc_wilson_hi)}] "
                f"[{_f(r.acc_boot_lo)}, {_f(r.acc_boot_hi)}] "
                f"| {_f(r.auc)} [{_f(r.auc_boot_lo)}, {_f(r.auc_boot_hi)}] | {_f(r.brier)} |")

    pooled = table[table["time_bin"] == "all"]
    timed = table[(table["time_bin"] != "all") & table["method"].isin(list(methods))]
    timed = timed.sort_values(["method", "group"], kind="stable")
    return "\n".join([f"Per `{group_name}`, all frames:", "", head, sep,
                      *(line(r) for r in pooled.itertuples(index=False)), "",
                      "Per time before the lane change (t = (frame - lc_frame) x 0.1 s):", "",
                      head, sep, *(line(r) for r in timed.itertuples(index=False))])


def plot_split_accuracy(table: pd.DataFrame, out: str | os.PathLike[str], group_name: str,
                        methods: Sequence[str] = SHOWN_METHODS, title: str = "") -> Path:
    """Frame accuracy vs time relative to the lane change, one line per group (Wilson bars,
    shaded: the case bootstrap), one panel per method."""
    timed = table[table["time_bin"] != "all"]
    methods = [m for m in methods if m in set(timed["method"])]
    fig = Figure(figsize=(4.2 * len(methods), 3.8))
    axes = np.atleast_1d(fig.subplots(1, len(methods), sharey=True))
    for ax, m in zip(axes, methods, strict=True):
        for gname, part in timed[timed["method"] == m].groupby("group", sort=False):
            part = part.sort_values("t_lo_s")
            t = (part["t_lo_s"].to_numpy() + part["t_hi_s"].to_numpy()) / 2
            acc = part["accuracy"].to_numpy()
            err = np.clip(np.vstack([acc - part["acc_wilson_lo"].to_numpy(),
                                     part["acc_wilson_hi"].to_numpy() - acc]), 0.0, None)
            label = f"{group_name}={gname}" if gname != "all" else "all cases"
            line = ax.errorbar(t, acc, yerr=err, marker="o", capsize=3, label=label)
            ax.fill_between(t, part["acc_boot_lo"], part["acc_boot_hi"], alpha=0.15,
                            color=line[0].get_color())
        ax.axhline(0.5, color="k", lw=0.6, ls=":")
        ax.axvline(0.0, color="k", lw=0.6, ls="--")
        ax.set_title(f"{METHODS[m]}", fontsize=9)
        ax.set_xlabel("time relative to the lane change (s)")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("frame accuracy (bars: Wilson, band: case bootstrap)")
    axes[0].legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    return atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight",
                                                      format="png"))
