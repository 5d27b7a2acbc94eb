"""Two arms of one method, e.g. the same seeds trained by two trainers: each arm's mean over
its seeds with a 95 % Student-t interval, and the Welch difference between them.

`compare_arms(reference, runs, method)` reads the evaluations (on `backend`) of every seed of
`method` in two results folders (their `runs/` folders, as `socialdrive table` reads them) and
reports, per endpoint (success and collision rate), each arm's mean with its 95 % t interval
over seeds, the difference runs - reference with its Welch 95 % interval over seeds
(`comparisons.welch_difference`), and whether the second arm's mean lies inside the
reference's interval (docs/runs.md, "The JAX trainer against the torch trainer").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import t as student_t

from socialdrive.runs.folder import ResultsFiles
from socialdrive.runs.trainers import open_run
from socialdrive.studies.learners.comparisons import welch_difference
from socialdrive.studies.learners.table import runs_on_disk

ENDPOINTS = ("success_rate", "collision_rate")


def t_interval(values: Sequence[float]) -> tuple[float, float, float]:
    """The mean and its 95 % Student-t interval (n - 1 degrees of freedom); n >= 2."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        raise ValueError(f"a t interval needs >= 2 values, got {x.size}")
    half = float(student_t.ppf(0.975, x.size - 1)) * float(x.std(ddof=1)) / math.sqrt(x.size)
    m = float(x.mean())
    return m, m - half, m + half


def arm_values(results_dir: str | Path, method: str, backend: str = "batch") -> dict[int, dict]:
    """Seed -> evaluation summary of every run of `method` in the results folder (ValueError
    naming a run without its evaluation, or a folder without runs of `method`)."""
    runs_dir = ResultsFiles(results_dir).runs
    seeds = runs_on_disk(runs_dir).get(method)
    if not seeds:
        raise ValueError(f"{runs_dir}: no runs of {method}")
    out = {}
    for k in seeds:
        run = open_run(runs_dir, method, k)
        ev = run.current_evaluation(backend)
        if ev is None:
            raise ValueError(f"{run.dir}: no evaluation ({run.files.eval_file(backend).name}); "
                             f"`socialdrive evaluate --method {method} --run {run.dir}` first")
        out[k] = ev["summary"]
    return out


@dataclass(frozen=True)
class ArmRow:
    endpoint: str
    reference: tuple[float, float, float]
    runs: tuple[float, float, float]
    difference: tuple[float, float, float]

    @property
    def inside(self) -> bool:
        """The second arm's mean lies inside the reference's interval."""
        return self.reference[1] <= self.runs[0] <= self.reference[2]


def compare_arms(reference: str | Path, runs: str | Path, method: str,
                 backend: str = "batch") -> tuple[list[ArmRow], list[int], list[int]]:
    """The rows per endpoint, and each arm's seeds."""
    a, b = arm_values(reference, method, backend), arm_values(runs, method, backend)
    rows = []
    for e in ENDPOINTS:
        ra, rb = [a[k][e] for k in sorted(a)], [b[k][e] for k in sorted(b)]
        rows.append(ArmRow(e, t_interval(ra), t_interval(rb), welch_difference(rb, ra)))
    return rows, sorted(a), sorted(b)


def arms_markdown(rows: Sequence[ArmRow], reference: str | Path, runs: str | Path, method: str,
                  seeds: tuple[Sequence[int], Sequence[int]], header: str) -> str:
    pct = lambda t: f"{100 * t[0]:.2f} [{100 * t[1]:.2f}, {100 * t[2]:.2f}]"  # noqa: E731
    sgn = lambda t: f"{100 * t[0]:+.2f} [{100 * t[1]:+.2f}, {100 * t[2]:+.2f}]"  # noqa: E731
    lines = [header.rstrip("\n"), "", f"# {method}: {runs} against {reference}", "",
             f"Each arm's mean over its seeds with a 95 % Student-t interval (reference: "
             f"{len(seeds[0])} seeds, {runs}: {len(seeds[1])}); the difference {runs} - "
             f"{reference} with its Welch 95 % interval over seeds; rates in %.", "",
             f"| endpoint | {reference} | {runs} | difference | inside the reference's "
             f"interval |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.endpoint} | {pct(r.reference)} | {pct(r.runs)} | "
                     f"{sgn(r.difference)} | {'yes' if r.inside else 'no'} |")
    return "\n".join(lines) + "\n"
