"""`intent belief`: the AUC helper by hand, the traces' offsets, the comparison's outputs."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.studies.intention.belief import (
    OFFSETS,
    BeliefTraces,
    auc,
    auc_by_offset,
    auc_rows,
    compare_beliefs,
)


def test_auc_by_hand():
    # positives 0.9, 0.4; negatives 0.5, 0.1: of the 4 pairs the positive is higher in 3
    assert auc([1, 1, 0, 0], [0.9, 0.4, 0.5, 0.1]) == pytest.approx(0.75)
    # a tie counts a half: pairs (0.5 vs 0.5) 1/2, (0.5 vs 0.2) 1, (0.8 vs both) 2 -> 3.5 / 4
    assert auc([1, 1, 0, 0], [0.5, 0.8, 0.5, 0.2]) == pytest.approx(0.875)
    assert auc([1, 0, 0], [0.1, 0.2, 0.3]) == 0.0
    assert math.isnan(auc([1, 1], [0.2, 0.3]))


def test_the_bootstrap_rows_are_the_auc():
    rng = np.random.default_rng(0)
    labels = rng.random((5, 30)) < 0.4
    scores = np.round(rng.random((5, 30)), 1)  # ties
    want = [auc(y, s) for y, s in zip(labels, scores, strict=True)]
    np.testing.assert_allclose(auc_rows(labels, scores), want, rtol=1e-12)
    assert math.isnan(auc_rows(np.ones((1, 3), bool), np.ones((1, 3)))[0])


def test_auc_without_sklearn_is_the_same(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "sklearn.metrics", None)  # the import fails: scipy's ranks
    assert auc([1, 1, 0, 0], [0.5, 0.8, 0.5, 0.2]) == pytest.approx(0.875)


def _traces():
    """Two episodes of 6 policy steps committing at step 4, one yielding (P rising), one passing."""
    t = BeliefTraces("toy", "merge", 2, 2.0)
    t.yields, t.commit, t.case_tv = [True, False], [4, 2], [0, 0]
    t.p["filter"] = [np.array([0.4, 0.5, 0.6, 0.7, 0.8, 0.9]), np.array([0.4, 0.3, 0.2, 0.1])]
    t.p["network"] = [np.array([0.4] * 6), np.array([0.4, 0.4, 0.6, 0.6])]
    return t


def test_the_offsets_pick_the_steps_from_the_commit():
    t = _traces()
    labels, scores = t.at_offset(-1.0)  # 2 steps before: steps 2 and 0
    assert labels.tolist() == [True, False]
    assert scores["filter"].tolist() == [0.6, 0.4] and scores["network"].tolist() == [0.4, 0.4]
    labels, _ = t.at_offset(-3.0)  # 6 steps before: neither episode has it
    assert labels.size == 0
    labels, scores = t.at_offset(1.0)  # steps 6 (none: the first has 6) and 4 (none)
    assert labels.size == 0
    rows = auc_by_offset(t, (-1.0, 0.0), n_boot=50)
    assert rows[0].auc["filter"][0] == 1.0 and rows[0].auc["network"][0] == 0.5
    assert rows[1].auc["network"][0] == 0.0  # 0.4 (yielding) against 0.6 (passing)
    assert rows[1].difference[0] == pytest.approx(1.0)


def test_compare_beliefs_records_the_case_tv_before_the_commit():
    tr = compare_beliefs(40, {"preset": "interactive"}, seed=2)
    assert len(tr.commit) + tr.dropped == 40 and len(tr.commit) > 30
    for i, c in enumerate(tr.commit):
        assert 0 <= c < len(tr.p["filter"][i]) == len(tr.p["network"][i])
        assert tr.p["filter"][i][0] == pytest.approx(16 / 36)  # the prior at the first step
    rows = auc_by_offset(tr, OFFSETS, n_boot=100)
    assert [r.offset for r in rows] == list(OFFSETS)
    at_commit = rows[OFFSETS.index(0.0)]
    assert at_commit.n == len(tr.commit)
    assert at_commit.auc["filter"][0] > 0.8  # the filter has seen the yielders brake


def test_cli_writes_the_table_and_the_png(tmp_path):
    out = tmp_path / "auc.md"
    res = CliRunner().invoke(app, ["intent", "belief", "--preset", "interactive", "--episodes",
                                   "30", "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert text.startswith("command: ") and re.search(r"^revision: \S+", text, re.M)
    assert "| +0.0 |" in text and "## preset interactive, policy merge" in text
    png = out.with_suffix(".png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and b"revision" in png
    bad = CliRunner().invoke(app, ["intent", "belief", "--out", str(tmp_path / "a.txt")])
    assert bad.exit_code == 2 and ".md" in bad.output


def test_an_estimator_of_your_own_is_a_source_beside_the_two(tmp_path):
    """The belief filter again, as an estimator of your own (`BeliefEstimator`): its P(yield),
    step by step, is the filter's own, so its AUCs are the filter's; the table and the figure
    take one more column and curve, the two sources' numbers unchanged."""
    from socialdrive.agents.estimators import BeliefEstimator

    plain = compare_beliefs(40, {"preset": "interactive"}, seed=2)
    tr = compare_beliefs(40, {"preset": "interactive"}, seed=2,
                         estimators={"mine": BeliefEstimator()})
    assert tr.sources == ("filter", "network", "mine")
    for i in range(len(tr.commit)):
        np.testing.assert_array_equal(tr.p["mine"][i], tr.p["filter"][i])
        np.testing.assert_array_equal(tr.p["network"][i], plain.p["network"][i])
    rows = auc_by_offset(tr, OFFSETS, n_boot=50)
    assert all(r.auc["mine"][0] == r.auc["filter"][0] for r in rows)
    out = tmp_path / "auc.md"
    res = CliRunner().invoke(app, ["intent", "belief", "--preset", "interactive", "--episodes",
                                   "30", "--out", str(out), "--estimator", "belief"])
    assert res.exit_code == 0, res.output
    assert "| AUC belief |" in out.read_text()
    with pytest.raises(ValueError, match="may not be named 'filter'"):
        compare_beliefs(5, {"preset": "interactive"}, estimators={"filter": BeliefEstimator()})
