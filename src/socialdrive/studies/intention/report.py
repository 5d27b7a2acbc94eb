"""Markdown rendering of an evaluation result."""

from __future__ import annotations

import math

from socialdrive.studies.intention.crossval import METHODS, EvaluationResult


def _fmt(x: float, digits: int = 3) -> str:
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "never" if x < 0 else "inf"
    return f"{x:.{digits}f}"


def scores_table(result: EvaluationResult) -> str:
    """The per-method table (markdown)."""
    lines = [
        "| method | frame accuracy | ROC AUC | Brier | median settle time before LC (s) "
        "| cases settled | settled by LC |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in result.scores:
        lines.append(
            f"| {METHODS[s.method]} (`{s.method}`) | {_fmt(s.accuracy)} | {_fmt(s.auc)} "
            f"| {_fmt(s.brier)} | {_fmt(s.median_settle_s, 1)} | {s.n_settled}/{s.n_cases} "
            f"| {s.n_settled_before_lc}/{s.n_cases} |"
        )
    return "\n".join(lines)


def render_markdown(result: EvaluationResult, title: str = "Intention model evaluation") -> str:
    """A self-contained markdown section: settings, data summary, the scores table, notes."""
    s = result.settings
    summary = ", ".join(f"{k}={v}" for k, v in result.summary.items())
    return "\n".join([
        f"## {title}",
        "",
        f"Mode: {result.mode}. BN: k={s.k} equal-width bins, p1={s.p1}, p2={s.p2}. "
        f"Filter: temper={s.temper}, forget={s.forget}, eps={s.eps}. "
        f"Frames: {'up to the lane-change point only' if s.before_lc else 'all'}."
        + ("" if s.features == "paper" else f" Features: {s.features}."),
        "",
        f"Data: {summary}.",
        "",
        *([f"**Skipped cases** (the only case of their class, so leaving them out leaves one "
           f"class in training; not scored): {', '.join(result.skipped_cases)}.", ""]
          if result.skipped_cases else []),
        scores_table(result),
        "",
        "Accuracy, AUC and Brier are pooled over all test frames (threshold 0.5). "
        "Settle time: per case, the time before the lane-change point from which P(yield) "
        "stays on the correct side of 0.5 until the case's last frame (negative = only after "
        "the lane-change point, never = wrong at the last frame; never-settled cases rank "
        "last in the median).",
        "",
    ])
