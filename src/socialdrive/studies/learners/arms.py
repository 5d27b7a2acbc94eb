"""Two arms of one method, e.g. the same seeds trained by two trainers, or of two methods in
two folders (a follow-up against an arm of record): each arm's mean over its seeds with a 95 %
Student-t interval, and the Welch difference between them.

`compare_arms(reference, runs, method)` reads the evaluations (on `backend`) of every seed of
`method` in two results folders (their `runs/` folders, as `socialdrive table` reads them) and
reports, per endpoint (success and collision rate), each arm's mean with its 95 % t interval
over seeds, the difference runs - reference with its Welch 95 % interval over seeds
(`hypotheses.welch_test`), and whether the second arm's mean lies inside the
reference's interval (docs/runs.md, "The JAX trainer against the torch trainer"). With
`reference_method` (another method of the reference folder: the `dense` follow-up's
DQN-oracle-aligned against `results/dense`'s DQN, docs/studies/us101.md) also Welch's p, Holm's
adjustment over the two endpoints and the pre-registered rule's verdict
(`hypotheses.verdict`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from socialdrive.intervals import t_interval
from socialdrive.runs.folder import ResultsFiles
from socialdrive.runs.trainers import open_run
from socialdrive.studies.learners.hypotheses import holm, verdict, welch_test
from socialdrive.studies.learners.table import runs_on_disk

ENDPOINTS = ("success_rate", "collision_rate")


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
    p: float = math.nan  # Welch's two-sided p (`hypotheses.welch_test`)
    p_holm: float = math.nan  # Holm over the rows' endpoints

    @property
    def inside(self) -> bool:
        """The second arm's mean lies inside the reference's interval."""
        return self.reference[1] <= self.runs[0] <= self.reference[2]


def compare_arms(reference: str | Path, runs: str | Path, method: str,
                 backend: str = "batch", reference_method: str | None = None
                 ) -> tuple[list[ArmRow], list[int], list[int]]:
    """The rows per endpoint (runs' `method` - reference's `reference_method`, by default the
    same method), and each arm's seeds."""
    a = arm_values(reference, reference_method or method, backend)
    b = arm_values(runs, method, backend)
    tests = []
    for e in ENDPOINTS:
        ra, rb = [a[k][e] for k in sorted(a)], [b[k][e] for k in sorted(b)]
        tests.append((e, ra, rb, welch_test(rb, ra)))
    rows = [ArmRow(e, t_interval(ra), t_interval(rb), (w["difference"], w["lo"], w["hi"]),
                   w["p"], p_holm)
            for (e, ra, rb, w), p_holm in zip(tests, holm([t[3]["p"] for t in tests]),
                                               strict=True)]
    return rows, sorted(a), sorted(b)


def arms_verdict(rows: Sequence[ArmRow]) -> str:
    """The pre-registered rule (`hypotheses.verdict`) on the rows' success and collision."""
    by = {r.endpoint: {"difference": r.difference[0], "lo": r.difference[1],
                       "p_holm": r.p_holm} for r in rows}
    return verdict(by["success_rate"], by["collision_rate"])


def arms_markdown(rows: Sequence[ArmRow], reference: str | Path, runs: str | Path, method: str,
                  seeds: tuple[Sequence[int], Sequence[int]], header: str,
                  reference_method: str | None = None) -> str:
    pct = lambda t: f"{100 * t[0]:.2f} [{100 * t[1]:.2f}, {100 * t[2]:.2f}]"  # noqa: E731
    sgn = lambda t: f"{100 * t[0]:+.2f} [{100 * t[1]:+.2f}, {100 * t[2]:+.2f}]"  # noqa: E731
    against = reference_method not in (None, method)
    title = (f"# {method} ({runs}) against {reference_method} ({reference})" if against
             else f"# {method}: {runs} against {reference}")
    ref_label = f"{reference_method}, {reference}" if against else f"{reference}"
    run_label = f"{method}, {runs}" if against else f"{runs}"
    lines = [header.rstrip("\n"), "", title, "",
             f"Each arm's mean over its seeds with a 95 % Student-t interval (reference: "
             f"{len(seeds[0])} seeds, {runs}: {len(seeds[1])}); the difference {runs} - "
             f"{reference} with its Welch 95 % interval over seeds, Welch's two-sided p and "
             f"Holm's adjustment over the two endpoints; rates in %.", "",
             f"| endpoint | {ref_label} | {run_label} | difference | Welch p | Holm p | inside "
             f"the reference's interval |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.endpoint} | {pct(r.reference)} | {pct(r.runs)} | "
                     f"{sgn(r.difference)} | {r.p:.4f} | {r.p_holm:.4f} | "
                     f"{'yes' if r.inside else 'no'} |")
    if against:
        lines += ["", f"By the pre-registered rule (supported when the success difference is "
                      f"> 0 with Holm p < 0.05 and the collision interval is not above 0; on "
                      f"both endpoints when the collision difference is also < 0 with Holm "
                      f"p < 0.05): **{arms_verdict(rows)}**."]
    return "\n".join(lines) + "\n"
