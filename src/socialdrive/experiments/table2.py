"""Table II: our numbers per (method, seed) and pooled over seeds, beside the paper's."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from socialdrive.atomic import atomic_write_text
from socialdrive.experiments.evaluate import METRICS, pool_seeds

#: the paper's Table II (5000 test episodes, one run, no intervals): collision %, success %,
#: average reward, average speed (m/s)
PAPER_TABLE_II: dict[str, tuple[float, float, float, float]] = {
    "A2C": (20.98, 78.16, 6.69, 25.82),
    "DQN": (16.74, 83.10, 7.87, 26.58),
    "D3QN": (16.22, 83.34, 8.21, 26.41),
    "Double DQN": (15.96, 83.82, 8.65, 24.91),
    "Dueling DQN": (14.84, 84.76, 8.83, 26.92),
    "DQN-YI": (7.52, 92.02, 10.63, 26.20),
}

COLUMNS = ["method", "seed", "episodes"] + [
    c for m in METRICS for c in (m, f"{m}_lo", f"{m}_hi")]


def table_rows(per_run: Mapping[str, Mapping[int, Mapping[str, float]]]) -> list[dict[str, Any]]:
    """One row per (method, seed) and one pooled row per method (seed `all`)."""
    rows: list[dict[str, Any]] = []
    for method, seeds in per_run.items():
        for seed in sorted(seeds):
            rows.append({"method": method, "seed": seed, **_pick(seeds[seed])})
        rows.append({"method": method, "seed": "all",
                     **_pick(pool_seeds([seeds[s] for s in sorted(seeds)]))})
    return rows


def _pick(summary: Mapping[str, float]) -> dict[str, Any]:
    return {c: summary[c] for c in COLUMNS[2:]}


def write_csv(path: str | Path, rows: Sequence[dict[str, Any]]) -> Path:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return atomic_write_text(path, buf.getvalue())


def _pct(r: Mapping[str, Any], m: str) -> str:
    return f"{100 * r[m]:.2f} [{100 * r[m + '_lo']:.2f}, {100 * r[m + '_hi']:.2f}]"


def _num(r: Mapping[str, Any], m: str) -> str:
    return f"{r[m]:.2f} [{r[m + '_lo']:.2f}, {r[m + '_hi']:.2f}]"


def render_markdown(rows: Sequence[dict[str, Any]], header: str, notes: Sequence[str] = (),
                    sections: Sequence[Sequence[str]] = ()) -> str:
    """The table (pooled rows beside the paper's), the per-seed rows, then each of `sections`
    (markdown lines) and the notes."""
    pooled = [r for r in rows if r["seed"] == "all"]
    seeds = {r["method"]: sum(1 for x in rows if x["method"] == r["method"] and x["seed"] != "all")
             for r in pooled}
    lines = [header.rstrip(), "",
             "Ours: pooled over training seeds, mean with a 95 % Student-t interval across seeds "
             "(one seed: Wilson for rates, bootstrap for means, over its episodes). "
             "Paper: Table II as printed (one run, no intervals).", "",
             "| method | seeds | episodes | collision % (ours) | paper | success % (ours) | "
             "paper | neither % (ours) | avg reward (ours) | paper | avg speed m/s (ours) | "
             "paper |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in pooled:
        p = PAPER_TABLE_II.get(r["method"])
        pc = [f"{v:.2f}" for v in p] if p else ["", "", "", ""]
        lines.append(f"| {r['method']} | {seeds[r['method']]} | {int(r['episodes'])} | "
                     f"{_pct(r, 'collision_rate')} | {pc[0]} | {_pct(r, 'success_rate')} | "
                     f"{pc[1]} | {_pct(r, 'neither_rate')} | {_num(r, 'avg_reward')} | {pc[2]} | "
                     f"{_num(r, 'avg_speed')} | {pc[3]} |")
    lines += ["", "Per seed:", "",
              "| method | seed | collision % | success % | neither % | avg reward | avg speed |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r["seed"] == "all":
            continue
        lines.append(f"| {r['method']} | {r['seed']} | {_pct(r, 'collision_rate')} | "
                     f"{_pct(r, 'success_rate')} | {_pct(r, 'neither_rate')} | "
                     f"{_num(r, 'avg_reward')} | {_num(r, 'avg_speed')} |")
    for sec in sections:
        if sec:
            lines += [""] + list(sec)
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"
