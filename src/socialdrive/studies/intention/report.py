"""Markdown rendering of an evaluation result, and the report `socialdrive intent evaluate`
writes (`evaluation_report`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from socialdrive.intent.frames_table import lane_change_frames
from socialdrive.provenance import provenance_header
from socialdrive.studies.intention.crossval import METHODS, EvaluationResult
from socialdrive.studies.intention.group_scores import group_table_markdown, scores_by_group
from socialdrive.studies.intention.splits import split_markdown, split_scores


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


@dataclass(frozen=True)
class EvaluationReport:
    """What `socialdrive intent evaluate` writes: the markdown, and the split scores (None
    unless asked for) for their CSV and figure."""

    text: str
    split_table: pd.DataFrame | None


def evaluation_report(result: EvaluationResult, frames: pd.DataFrame,
                      case_groups: pd.Series | None = None, group_by: str | None = None,
                      groups_name: str = "", splits: bool = False) -> EvaluationReport:
    """The evaluation's markdown: the scores, per `group_by` group of the test cases when
    `case_groups` is given, and with `splits` the scores per group and per time bin before the
    lane change (`frames`: the test frames, whose lane-change points the bins are read from)."""
    text = render_markdown(result)
    if case_groups is not None and group_by is not None:
        table = scores_by_group(result.predictions, case_groups)
        text += (f"\nScores per `{group_by}` of the test cases ({groups_name}):\n\n"
                 + group_table_markdown(table, group_by) + "\n")
    if not splits:
        return EvaluationReport(text, None)
    split_table = split_scores(result.predictions, lane_change_frames(frames), case_groups)
    note = ("" if case_groups is not None else
            " No --groups: one group (NGSIM cases have label = outcome by construction: "
            "their label is the outcome rule).")
    text += ("\nScores split by group and by time before the lane change (95 % "
             "intervals: Wilson over frames, bootstrap over cases)." + note + "\n\n"
             + split_markdown(split_table, group_by or "group") + "\n\n```\n"
             + provenance_header() + "```\n")
    return EvaluationReport(text, split_table)
