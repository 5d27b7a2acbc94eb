"""The VOI map: `socialdrive voi` over a grid of config knobs, as a CSV and a heat map.

Each cell of the grid is a config (the base overrides, then one value per axis) on which the
policies of the VOI (`VOI_POLICIES`) play the same episodes (`socialdrive.studies.voi.value.run_voi`); a row of
the CSV holds the cell's knob values, each policy's collision / success / neither rates with
their Wilson 95 % intervals, and voi_success, recovered (estimate's share) and recovered_belief
(estimate-belief's) with their paired bootstrap intervals.  Cells are written as they finish (atomically), so an interrupted map resumes: a
rerun with the same settings and output reuses the rows whose settings match (the `cell` column,
the JSON of the cell's config, episodes, seed, threshold and model), and runs the others. A
rerun that would drop rows of the earlier map (a value or an axis gone, other settings) is
refused, naming them, unless `force`; one process at a time writes a map (`map_lock`).

The heat map: the first axis down, the second across, one panel per value of the third axis
(across) and of the fourth (down); each cell coloured by voi_success and labelled with it and its interval; a cell whose interval
lies at or above `GOAL` points is framed.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from socialdrive.atomic import atomic_write
from socialdrive.runs.folder import folder_lock
from socialdrive.sim.config import DEFAULTS, make_config
from socialdrive.studies.voi.value import VOI_POLICIES, VoiSettings, run_voi, voi_row

GOAL = 10.0  # points of success: the goal for voi_success's interval
#: what a heat map can colour: the column, its interval's columns, the colour bar's label
METRICS = {
    "voi_success": ("voi_lo", "voi_hi", "voi_success (points): success(oracle) - best blind"),
    "voi_planner": ("voi_planner_lo", "voi_planner_hi",
                    "voi_planner (points): success(planner-informed) - success(planner-blind)"),
}
MAX_AXES = 4


@dataclass(frozen=True)
class Axis:
    """One knob of the map: a config key and the values it takes."""

    key: str
    values: tuple[Any, ...]

    def label(self, value: Any) -> str:
        if value is None:
            return "none"
        if isinstance(value, list | tuple):
            return "[" + ", ".join(Axis.label(self, v) for v in value) + "]"
        return f"{value:g}" if isinstance(value, float) else str(value)


def parse_axis(text: str) -> Axis:
    """``KEY=V1,V2,...`` with JSON values (``none``/``null`` for None; a range as ``[lo,hi]``; a
    bare word as a string): an `Axis`.

    Raises:
        ValueError: naming the option text, when it is not of that form, the key is unknown
            or a value is not JSON.
    """
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key or not rest.strip():
        raise ValueError(f"--axis {text!r}: give KEY=V1,V2,... e.g. tv_count=1,2,3,4")
    if key not in DEFAULTS:
        raise ValueError(f"--axis {text!r}: unknown config key {key!r}; allowed keys: "
                         f"{sorted(DEFAULTS)}")
    values = []
    for raw in _split_top_level(rest):
        raw = raw.strip()
        if raw.lower() in ("none", "null"):
            values.append(None)
            continue
        try:
            values.append(json.loads(raw))
        except json.JSONDecodeError as exc:
            if not re.fullmatch(r"[A-Za-z_][\w-]*", raw):
                raise ValueError(f"--axis {text!r}: value {raw!r} is not a number, a word or "
                                 "JSON") from exc
            values.append(raw)  # a bare word: a string (yielding, passing, a preset name)
    if len(set(map(json.dumps, values))) != len(values):
        raise ValueError(f"--axis {text!r}: a value is repeated")
    return Axis(key, tuple(values))


def _split_top_level(text: str) -> list[str]:
    """`text` split at the commas outside brackets: "1,[0.5,1.5],none" -> 3 values."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return [*parts, text[start:]]


@dataclass(frozen=True)
class MapSettings:
    """A map: the base `VoiSettings` (its config the base overrides) and 1 to `MAX_AXES` axes."""

    base: VoiSettings
    axes: tuple[Axis, ...]

    def __post_init__(self) -> None:
        if not 1 <= len(self.axes) <= MAX_AXES:
            raise ValueError(f"voi map: give 1 to {MAX_AXES} --axis options, got {len(self.axes)}")
        keys = [a.key for a in self.axes]
        if len(set(keys)) != len(keys):
            raise ValueError(f"voi map: an --axis key is repeated ({keys})")
        for cell in self.cells():  # every cell's config validated before any work
            try:
                make_config(cell)
            except ValueError as exc:
                raise ValueError(f"voi map cell {self.describe(cell)}: {exc}") from exc

    def cells(self) -> list[dict[str, Any]]:
        """Each cell's config overrides: the base, then one value per axis (first axis slowest)."""
        out = []
        for values in itertools.product(*(a.values for a in self.axes)):
            out.append({**dict(self.base.config), **dict(zip((a.key for a in self.axes), values,
                                                             strict=True))})
        return out

    def describe(self, cell: Mapping[str, Any]) -> str:
        return " ".join(f"{a.key}={a.label(cell[a.key])}" for a in self.axes)

    def cell_key(self, cell: Mapping[str, Any]) -> str:
        """What a row's numbers depend on: the cell's config, episodes, seed, threshold, model."""
        model = "packaged-sim" if self.base.model is None else _model_digest(self.base.model)
        key = {"config": dict(sorted(cell.items())), "episodes": self.base.episodes,
               "seed": self.base.seed, "threshold": self.base.threshold,
               "backend": self.base.backend, "model": model}
        if self.base.planners:  # the planners' rows depend on their settings
            key["planners"] = {"copies": self.base.planner_copies,
                               "horizon": self.base.planner_horizon}
        return json.dumps(key, sort_keys=True)


def _model_digest(model) -> str:
    from socialdrive.intent.model_io import model_to_dict

    text = json.dumps(model_to_dict(model), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cell_row(settings: MapSettings, cell: Mapping[str, Any]) -> dict[str, Any]:
    """One cell run: its CSV row (the cell's knob labels, then `voi.voi_row`)."""
    s = replace(settings.base, config=dict(cell))
    row: dict[str, Any] = {a.key: a.label(cell[a.key]) for a in settings.axes}
    row.update(voi_row(s, run_voi(s, progress=False)))
    row["cell"] = settings.cell_key(cell)
    return row


def run_map(settings: MapSettings, out: str | os.PathLike[str],
            on_cell: Callable[[str, dict[str, Any], bool], None] | None = None,
            force: bool = False) -> pd.DataFrame:
    """Every cell, reusing the rows of `out` whose `cell` matches; `out` rewritten after each cell.

    A row of `out` that this map would not keep (a value or an axis no longer in the map, or
    other settings: episodes, seed, threshold, backend, model, base config) is dropped only with
    `force`; without, ValueError naming the rows, before any cell runs.
    `on_cell(description, row, reused)` is called after each cell (progress).
    """
    done: dict[str, dict[str, Any]] = {}
    path = Path(out)
    cells = settings.cells()
    keys = [settings.cell_key(c) for c in cells]
    if path.exists():
        try:
            old = pd.read_csv(path, keep_default_na=False, na_values=[""],
                              dtype={a.key: str for a in settings.axes})  # labels, as written
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not a VOI map CSV ({exc}); give another --out") from exc
        if "cell" not in old.columns:
            raise ValueError(f"{path}: not a VOI map CSV (no 'cell' column); give another --out")
        done = {r["cell"]: r for r in old.to_dict("records")}
        dropped = [r for k, r in done.items() if k not in set(keys)]
        if dropped and not force:
            raise ValueError(_dropped_message(path, settings, list(old.columns), dropped, keys))
    rows: dict[str, dict[str, Any]] = {}
    for cell, key in zip(cells, keys, strict=True):
        reused = key in done
        rows[key] = done[key] if reused else cell_row(settings, cell)
        if not reused:  # this map's rows so far, and the ones still to reuse: nothing is lost
            later = [done[k] for k in keys if k in done and k not in rows]
            write_map_csv(pd.DataFrame([*rows.values(), *later]), path)
        if on_cell is not None:
            on_cell(settings.describe(cell), rows[key], reused)
    table = pd.DataFrame([rows[k] for k in keys])
    write_map_csv(table, path)
    return table


def _dropped_message(path: Path, settings: MapSettings, columns: list[str],
                     dropped: list[dict[str, Any]], keys: list[str]) -> str:
    """What `run_map` would drop of the map at `path`: each row by its knob values, and why."""
    first = f"{VOI_POLICIES[0]}_collision"  # the first column of `voi.voi_row`
    knobs = columns[:columns.index(first)] if first in columns else [
        c for c in columns if c in DEFAULTS]
    new = {}
    for k in keys:
        key = json.loads(k)
        new[json.dumps(key["config"], sort_keys=True)] = key
    parts = []
    for r in dropped:
        what = " ".join(f"{c}={r[c]}" for c in knobs) or "a row"
        try:
            key = json.loads(r["cell"])
        except (TypeError, ValueError):
            key = None
        same = (new.get(json.dumps(key.get("config"), sort_keys=True))
                if isinstance(key, dict) else None)
        if same is not None:
            differ = [f for f in sorted(same) if f != "config" and same[f] != key.get(f)]
            what += f" (with other {', '.join(differ)})"
        parts.append(what)
    shown = "; ".join(parts[:6]) + (f"; and {len(parts) - 6} more" if len(parts) > 6 else "")
    axes = [a.key for a in settings.axes]
    other = ("" if sorted(knobs) == sorted(axes) else
             f" (its axes: {', '.join(knobs) or 'none'}; this map's: {', '.join(axes)})")
    return (f"--out {path} holds {len(dropped)} row{'s' * (len(dropped) > 1)} of an earlier map "
            f"that this one would drop{other}: {shown}; give --force to replace "
            f"{'them' if len(dropped) > 1 else 'it'}, or another --out")


def map_lock(out: str | os.PathLike[str]) -> AbstractContextManager[None]:
    """The one writer of the map `out` (its CSV, .png and .md): the OS lock of
    `folder.folder_lock` on `.<name>.lock` beside it, held by `socialdrive voi-map` for its
    whole life; ValueError naming the map and the holder's pid when another process holds it."""
    path = Path(out)
    return folder_lock(path.parent / f".{path.name}.lock", path, "this map")


def write_map_csv(table: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    return atomic_write(path, lambda tmp: table.to_csv(tmp, index=False))


def map_png(table: pd.DataFrame, axes: Sequence[Axis], title: str = "",
            metric: str = "voi_success") -> bytes:
    """`map_figure` as PNG bytes."""
    import matplotlib.pyplot as plt

    fig = map_figure(table, axes, title, metric)
    try:
        buf = io.BytesIO()
        fig.savefig(buf, dpi=120, format="png")
        return buf.getvalue()
    finally:
        plt.close(fig)


def map_figure(table: pd.DataFrame, axes: Sequence[Axis], title: str = "",
               metric: str = "voi_success"):
    """The heat map of `metric` (a key of `METRICS`, points): axis 1 down, axis 2 across, a
    panel per axis-3 value (panels across) and per axis-4 value (panels down); a matplotlib
    Figure (the caller closes it)."""
    lo_col, hi_col, label = METRICS[metric]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows_axis = axes[0]
    cols_axis = axes[1] if len(axes) > 1 else None
    panel_axis = axes[2] if len(axes) > 2 else None
    panels = list(panel_axis.values) if panel_axis else [None]
    band_axis = axes[3] if len(axes) > 3 else None
    bands = list(band_axis.values) if band_axis else [None]
    col_values = list(cols_axis.values) if cols_axis else [None]
    t = table.astype({a.key: str for a in axes})
    vmax = max(GOAL * 1.5, float(np.nanmax(t[metric])) if len(t) else GOAL)
    vmin = min(0.0, float(np.nanmin(t[metric])) if len(t) else 0.0)
    width = 1.1 + 1.25 * len(col_values)
    fig, axs = plt.subplots(len(bands), len(panels),
                            figsize=(width * len(panels) + 1.2,
                                     (0.75 * len(rows_axis.values) + 0.9) * len(bands) + 0.7),
                            squeeze=False, constrained_layout=True)
    image = None
    for (b, band), (p, panel) in itertools.product(enumerate(bands), enumerate(panels)):
        ax = axs[b][p]
        grid = np.full((len(rows_axis.values), len(col_values)), np.nan)
        for i, rv in enumerate(rows_axis.values):
            for j, cv in enumerate(col_values):
                sel = t[rows_axis.key] == rows_axis.label(rv)
                if cols_axis:
                    sel &= t[cols_axis.key] == cols_axis.label(cv)
                if panel_axis:
                    sel &= t[panel_axis.key] == panel_axis.label(panel)
                if band_axis:
                    sel &= t[band_axis.key] == band_axis.label(band)
                hit = t[sel]
                if hit.empty:
                    continue
                r = hit.iloc[0]
                grid[i, j] = r[metric]
                dark = r[metric] < (vmin + vmax) / 2  # viridis: dark below the middle
                ax.text(j, i, f"{r[metric]:+.1f}\n[{r[lo_col]:+.1f}, {r[hi_col]:+.1f}]",
                        ha="center", va="center", fontsize=7.5, color="white" if dark else "black")
                if r[lo_col] >= GOAL:
                    ax.add_patch(plt.Rectangle((j - 0.45, i - 0.45), 0.9, 0.9, fill=False, lw=2.2,
                                               ec="red"))
        image = ax.imshow(grid, cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
        ax.set_yticks(range(len(rows_axis.values)),
                      [rows_axis.label(v) for v in rows_axis.values])
        ax.set_ylabel(rows_axis.key)
        if cols_axis:
            ax.set_xticks(range(len(col_values)), [cols_axis.label(v) for v in col_values])
            ax.set_xlabel(cols_axis.key)
        else:
            ax.set_xticks([])
        titles = [f"{a.key} = {a.label(v)}" for a, v in ((panel_axis, panel), (band_axis, band))
                  if a is not None]
        if titles:
            ax.set_title(", ".join(titles), fontsize=9)
    fig.colorbar(image, ax=axs.ravel().tolist(), shrink=0.9,
                 label=label)
    fig.suptitle(title or f"value of information; framed: 95 % interval >= {GOAL:g} points",
                 fontsize=10)
    return fig


def map_markdown(table: pd.DataFrame, settings: MapSettings, header: str) -> str:
    """The provenance and, per cell, the knob values, the blind policies' and the oracle's
    success, voi_success and recovered (the numbers a reader checks against the heat map)."""
    base = json.dumps(dict(settings.base.config), sort_keys=True) if settings.base.config else "{}"
    lines = [header.rstrip("\n"), "",
             f"VOI map: backend={settings.base.backend} episodes={settings.base.episodes} "
             f"seed={settings.base.seed} threshold={settings.base.threshold} base config {base}",
             "Rates in %, voi_success in points (paired bootstrap 95 %), recovered = estimate's "
             "share of it (the intention model's network), recovered_belief = estimate-belief's "
             "(the belief filter); 'goal' marks an interval at or above "
             f"{GOAL:g} points.", ""]
    keys = [a.key for a in settings.axes]
    policies = [p for p in VOI_POLICIES if f"{p}_success" in table.columns]
    shares = [c for c in ("recovered", "recovered_belief") if c in table.columns]
    planner = bool("voi_planner" in table.columns and table["voi_planner"].notna().any())
    lines.append("| " + " | ".join(keys) + " | " + " | ".join(policies) + " | "
                 "voi_success | " + "voi_planner | " * planner + " | ".join(shares)
                 + " | goal |")
    lines.append("|" + "---|" * (len(keys) + len(policies) + len(shares) + 2 + planner))

    def share(r, c):
        if not r["voi_lo"] > 0 or not math.isfinite(r[c]):
            return "n/a"
        return f"{r[c]:.2f} [{r[f'{c}_lo']:.2f}, {r[f'{c}_hi']:.2f}]"

    for _, r in table.iterrows():
        lines.append("| " + " | ".join(str(r[k]) for k in keys) + " | "
                     + " | ".join(f"{r[f'{p}_success']:.1f}" for p in policies)
                     + f" | {r['voi_success']:+.2f} [{r['voi_lo']:+.2f}, {r['voi_hi']:+.2f}] | "
                     + (f"{r['voi_planner']:+.2f} [{r['voi_planner_lo']:+.2f}, "
                        f"{r['voi_planner_hi']:+.2f}] | " if planner else "")
                     + " | ".join(share(r, c) for c in shares)
                     + f" | {'yes' if r['voi_lo'] >= GOAL else ''} |")
    return "\n".join(lines) + "\n"
