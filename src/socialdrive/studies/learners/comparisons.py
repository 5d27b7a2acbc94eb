"""The questions Table II leaves open: is a method's difference from DQN larger than the
seed-to-seed spread, and where do the collisions happen (a yielding or a passing TV)?

Differences are taken over training seeds (each seed's evaluation is one sample): the mean of
the per-seed values of the method minus that of the baseline, with a Welch 95 % interval
(unequal variances, Welch-Satterthwaite degrees of freedom). All methods are evaluated on the
same 5000 initial conditions, so the per-seed values differ only by what was learnt.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

PerRun = Mapping[str, Mapping[int, Mapping[str, float]]]


def welch_difference(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its Welch 95 % interval; needs two or more values on each side."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(x) < 2 or len(y) < 2:
        raise ValueError(f"welch_difference needs >= 2 values per side, got {len(x)} and {len(y)}")
    vx, vy = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    d = float(x.mean() - y.mean())
    se = math.sqrt(vx + vy)
    if se == 0.0:
        return d, d, d
    df = (vx + vy) ** 2 / (vx**2 / (len(x) - 1) + vy**2 / (len(y) - 1))
    from scipy.stats import t as student_t  # (here: scipy.stats costs a second to import)

    half = float(student_t.ppf(0.975, df)) * se
    return d, d - half, d + half


def render_differences(per_run: PerRun, baseline: str = "DQN",
                       metrics: Sequence[str] = ("collision_rate", "success_rate",
                                                 "avg_reward")) -> list[str]:
    """Markdown lines: each method minus `baseline`, per metric, with the Welch interval and
    whether it excludes 0. Empty when there are fewer than 2 seeds."""
    if baseline not in per_run or len(per_run[baseline]) < 2:
        return []
    base = per_run[baseline]
    head = " | ".join(f"{_label(m)} minus {baseline}" for m in metrics)
    lines = [f"Difference from {baseline} (mean over seeds, Welch 95 % interval over seeds; "
             f"* = the interval excludes 0):", "",
             f"| method | {head} |", "| --- |" + " --- |" * len(metrics)]
    for method, seeds in per_run.items():
        if method == baseline or len(seeds) < 2:
            continue
        cells = []
        for m in metrics:
            d, lo, hi = welch_difference([seeds[k][m] for k in sorted(seeds)],
                                         [base[k][m] for k in sorted(base)])
            scale = 100.0 if m.endswith("_rate") else 1.0
            star = " *" if lo > 0 or hi < 0 else ""
            cells.append(f"{scale * d:+.2f} [{scale * lo:+.2f}, {scale * hi:+.2f}]{star}")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return lines


def render_by_intention(per_intent: Mapping[str, Mapping[int, Mapping[str, Mapping[str, float]]]]
                        ) -> list[str]:
    """Markdown lines: collision and success rates split by the TV's hidden intention, mean
    over seeds (the per-seed range in brackets)."""
    if not per_intent:
        return []
    lines = ["By the TV's hidden intention (mean over seeds, [min, max] over seeds):", "",
             "| method | episodes with a yielding TV | collision % | success % | "
             "episodes with a passing TV | collision % | success % |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for method, seeds in per_intent.items():
        cells = []
        for lab in ("yielding", "passing"):
            got = [seeds[k][lab] for k in sorted(seeds) if lab in seeds[k]]
            if not got:
                cells += ["", "", ""]
                continue
            cells.append(f"{np.mean([g['episodes'] for g in got]):.0f}")
            for m in ("collision_rate", "success_rate"):
                v = 100.0 * np.array([g[m] for g in got])
                cells.append(f"{v.mean():.2f} [{v.min():.2f}, {v.max():.2f}]")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return lines


def _label(metric: str) -> str:
    return {"collision_rate": "collision %", "success_rate": "success %",
            "avg_reward": "avg reward", "avg_speed": "avg speed",
            "neither_rate": "neither %"}.get(metric, metric)
