"""`compare-arms`: two arms of one method, each arm's t interval and their Welch difference."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from socialdrive.studies.learners.arms import arms_markdown, compare_arms, t_interval
from tests.cli.refusal import refused

ROOT = Path(__file__).resolve().parents[3]
INTERACTIVE = ROOT / "results" / "interactive"


def test_t_interval_is_scipys():
    x = [0.91, 0.95, 0.97, 0.80, 0.99]
    m, lo, hi = t_interval(x)
    ref = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
    assert m == pytest.approx(np.mean(x)) and (lo, hi) == pytest.approx(ref)


def test_an_arm_against_itself_is_the_committed_table_and_a_zero_difference():
    """The committed interactive DQN arm against itself: each arm is the row Table II prints
    for it (its own pooling code), the difference 0, inside."""
    rows, a, b = compare_arms(INTERACTIVE, INTERACTIVE, "DQN")
    assert a == b == list(range(20))
    table = (INTERACTIVE / "table2.md").read_text()
    row = next(ln for ln in table.splitlines() if ln.startswith("| DQN | 20 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    md = arms_markdown(rows, "ref", "new", "DQN", (a, b), "command: x\n")
    assert f"| collision_rate | {cells[3]} | {cells[3]} |" in md
    assert f"| success_rate | {cells[5]} | {cells[5]} |" in md
    for r in rows:
        assert r.difference[0] == 0 and r.inside
    assert re.search(r"\| success_rate \| [^|]+ \| [^|]+ \| \+0\.00 \[-\d", md)


def test_the_cli_refuses_a_folder_without_the_method(tmp_path):
    refused(["compare-arms", "--reference", str(INTERACTIVE), "--runs", str(tmp_path),
             "--method", "DQN", "--out", str(tmp_path / "a.md")], "no run folders",
            absent="wrote")
