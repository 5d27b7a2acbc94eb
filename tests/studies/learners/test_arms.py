"""`compare-arms`: two arms of one method, each arm's t interval and their Welch difference."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from socialdrive.studies.learners.arms import arms_markdown, compare_arms
from tests.cli.refusal import refused

ROOT = Path(__file__).resolve().parents[3]
INTERACTIVE = ROOT / "results" / "interactive"


def test_an_arm_against_itself_is_the_committed_table_and_a_zero_difference():
    """The committed interactive DQN arm against itself: each arm is the row Table II prints
    for it (the committed numbers), the difference 0, inside."""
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


def test_a_follow_up_against_another_method_of_record_has_welch_holm_and_the_rule():
    """DQN-oracle-aligned of the committed us101 runs against the committed dense DQN arm (the
    mechanics of the dense follow-up, on folders that exist): the difference, Welch's p
    (scipy) and Holm over the two endpoints by hand, from the evaluation files read here."""
    import json

    from socialdrive.studies.learners.arms import arms_verdict

    dense, us101 = ROOT / "results" / "dense", ROOT / "results" / "us101"

    def rates(folder, slug, seeds, key):
        return [json.loads((folder / "runs" / slug / f"seed{k}" / "eval_batch.json")
                           .read_text())["summary"][key] for k in seeds]

    rows, a, b = compare_arms(dense, us101, "DQN-oracle-aligned",
                              reference_method="DQN")
    assert a == list(range(10)) and b[:10] == list(range(10))
    p = []
    for r in rows:
        ref, new = rates(dense, "dqn", a, r.endpoint), rates(us101, "dqn-oracle-aligned", b,
                                                            r.endpoint)
        assert r.difference[0] == pytest.approx(np.mean(new) - np.mean(ref))
        p.append(stats.ttest_ind(new, ref, equal_var=False).pvalue)
        assert r.p == pytest.approx(p[-1])
    lo, hi = sorted(p)
    holm = {lo: min(1, 2 * lo), hi: max(min(1, 2 * lo), hi)}
    assert [r.p_holm for r in rows] == pytest.approx([holm[x] for x in p])
    success = next(r for r in rows if r.endpoint == "success_rate")
    assert success.difference[0] < 0 and arms_verdict(rows) == "not supported"
    md = arms_markdown(rows, "d", "u", "DQN-oracle-aligned", (a, b), "command: x\n", "DQN")
    assert "# DQN-oracle-aligned (u) against DQN (d)" in md and "**not supported**" in md
