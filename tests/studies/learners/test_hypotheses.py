import csv
import json
import math

import numpy as np
import pytest
from scipy.stats import t as student_t
from scipy.stats import ttest_ind
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.runs.evaluate import METRICS
from socialdrive.runs.folder import RunFiles, file_sha256
from socialdrive.studies.learners.hypotheses import analyse, holm, recovered_share, welch_test


def test_welch_against_scipy_and_a_value_worked_by_hand():
    # by hand: a = 1, 2, 3 (mean 2, var 1), b = 4, 6, 8 (mean 6, var 4), n = 3 each:
    # se^2 = 1/3 + 4/3 = 5/3, t = -4 / sqrt(5/3) = -3.0984, df = (5/3)^2 / ((1/3)^2/2 + (4/3)^2/2)
    # = 50/17
    r = welch_test([1, 2, 3], [4, 6, 8])
    se, df = math.sqrt(5 / 3), 50 / 17
    half = student_t.ppf(0.975, df) * se
    assert r["difference"] == pytest.approx(-4.0)
    assert (r["lo"], r["hi"]) == pytest.approx((-4 - half, -4 + half))
    assert r["p"] == pytest.approx(2 * student_t.sf(4 / se, df))
    assert 0.05 < r["p"] < 0.06  # t = -3.10 on 2.94 df
    rng = np.random.default_rng(3)
    a, b = rng.normal(0.8, 0.05, 20), rng.normal(0.75, 0.02, 12)
    ref = ttest_ind(a, b, equal_var=False)
    r = welch_test(a, b)
    assert r["p"] == pytest.approx(ref.pvalue)
    assert (r["lo"], r["hi"]) == pytest.approx(tuple(ref.confidence_interval(0.95)))
    # no spread: the difference is certain (scipy gives nan)
    assert welch_test([0.5, 0.5], [0.25, 0.25])["p"] == 0.0
    assert welch_test([0.5, 0.5], [0.5, 0.5])["p"] == 1.0


def test_holm_on_hand_worked_examples():
    # sorted 0.005 (x4 = 0.02), 0.01 (x3 = 0.03), 0.03 (x2 = 0.06), 0.04 (x1 = 0.04 -> 0.06: the
    # adjusted p never decreases down the sorted list)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    # capped at 1: 0.3 x 4 = 1.2 -> 1; 0.5 x 3 -> 1; 0.6 x 2 -> 1; 0.9 -> 1 (monotone)
    assert holm([0.9, 0.3, 0.6, 0.5]) == pytest.approx([1.0, 1.0, 1.0, 1.0])
    assert holm([0.2, 0.001, 0.02, 0.3]) == pytest.approx([0.4, 0.004, 0.06, 0.4])


def test_h3_bootstrap_where_the_answer_is_known():
    # identical seeds: every resample is the full sample, the interval has zero width
    r = recovered_share([0.25] * 3, [0.375] * 3, [0.5] * 3, +1)
    assert (r["estimate"], r["lo"], r["hi"], r["kept"]) == (0.5, 0.5, 0.5, 1.0)
    # success: DQN 0.25, oracle 0.75 (denominator 0.5), DQN-YI's two seeds 0.25 and 0.75: a
    # resample's mean is 0.25, 0.5 or 0.75 with probabilities 1/4, 1/2, 1/4, so the share is
    # 0, 0.5 or 1: the 2.5 and 97.5 percentiles are 0 and 1
    r = recovered_share([0.25, 0.25], [0.25, 0.75], [0.75, 0.75], +1)
    assert (r["estimate"], r["lo"], r["hi"], r["kept"]) == (0.5, 0.0, 1.0, 1.0)
    # collisions: DQN 0.5, the oracle's seeds 0.25 and 0.75: the denominator DQN - oracle is
    # 0.25, 0 or -0.25 (1/4, 1/2, 1/4); only the first is kept, where the share is
    # (0.5 - 0.375) / 0.25 = 0.5; on the full sample the denominator is 0: undefined
    r = recovered_share([0.5, 0.5], [0.375, 0.375], [0.25, 0.75], -1)
    assert r["estimate"] is None
    assert (r["lo"], r["hi"]) == (0.5, 0.5)
    assert r["kept"] == pytest.approx(0.25, abs=0.02)  # 10000 draws: sd 0.004
    # the methods' seeds are redrawn independently: with DQN 0.25, 0.5 and the oracle 0.5,
    # 0.75 the denominator is 0 only when DQN's resample mean is 0.5 and the oracle's 0.5
    # (1/4 x 1/4); redrawn as pairs it would never be
    r = recovered_share([0.25, 0.5], [0.375, 0.375], [0.5, 0.75], +1)
    assert r["kept"] == pytest.approx(15 / 16, abs=0.01)
    # the collision form: (DQN - YI) / (DQN - oracle) = (0.2 - 0.15) / (0.2 - 0.1)
    r = recovered_share([0.2, 0.2], [0.15, 0.15], [0.1, 0.1], -1)
    assert r["estimate"] == pytest.approx(0.5) and r["kept"] == 1.0


def _per_run(success, collision):
    return {m: {k: {"success_rate": s, "collision_rate": c}
                for k, (s, c) in enumerate(zip(success[m], collision[m], strict=True))}
            for m in success}


def test_the_preregistered_support_rule():
    base = [0.80, 0.82, 0.84, 0.86, 0.88]
    col = [0.12, 0.10, 0.09, 0.08, 0.05]
    per_run = _per_run(
        {"DQN": base, "DQN-YI": [s + 0.10 for s in base], "DQN-oracle": [s + 0.10 for s in base]},
        {"DQN": col, "DQN-YI": col, "DQN-oracle": [c - 0.05 for c in col]})
    r = analyse(per_run)
    # H1: success up (Welch p ~ 1e-4), collisions unchanged: supported on success only;
    # H2: both up/down clearly: on both endpoints
    assert r["verdicts"] == {"H1": "supported", "H2": "supported on both endpoints"}
    assert [(t["hypothesis"], t["endpoint"]) for t in r["tests"]] == [
        ("H1", "success_rate"), ("H1", "collision_rate"),
        ("H2", "success_rate"), ("H2", "collision_rate")]
    assert r["tests"][0]["difference"] == pytest.approx(0.10)
    ps = [t["p"] for t in r["tests"]]
    assert [t["p_holm"] for t in r["tests"]] == pytest.approx(holm(ps))
    # collisions in the wrong direction (interval above 0): H1 not supported, success or not
    per_run["DQN-YI"] = _per_run({"x": [s + 0.10 for s in base]},
                                 {"x": [c + 0.05 for c in col]})["x"]
    assert analyse(per_run)["verdicts"]["H1"] == "not supported"
    # a success gain within the noise: not supported
    per_run["DQN-YI"] = _per_run({"x": [0.9, 0.8, 0.88, 0.82, 0.85]}, {"x": col})["x"]
    assert analyse(per_run)["verdicts"]["H1"] == "not supported"
    assert analyse({m: dict(list(v.items())[:1]) for m, v in per_run.items()}) is None


def _fake_run(runs_dir, method, seed, success, collision):
    """A run folder as `reproduce` leaves it (policy file, run.json, evaluation), with made-up
    numbers: `socialdrive table` reads nothing else."""
    files = RunFiles(runs_dir, method, seed)
    files.dir.mkdir(parents=True)
    files.policy.write_bytes(f"{method} {seed}".encode())
    files.write_manifest({"method": method, "status": "done", "settings": {"episodes": 3}})
    summary = {"episodes": 4}
    for m in METRICS:
        v = {"success_rate": success, "collision_rate": collision,
             "neither_rate": 1 - success - collision}.get(m, 1.0)
        summary.update({m: v, f"{m}_lo": v, f"{m}_hi": v})
    files.eval_file("batch").write_text(json.dumps({
        "settings": {"episodes": 4, "policy_sha256": file_sha256(files.policy)},
        "summary": summary}))


def test_table_writes_h1_h3_from_the_run_folders(tmp_path):
    success = {"DQN": [0.5, 0.625, 0.75], "DQN-YI": [0.625, 0.75, 0.875],
               "DQN-oracle": [0.75, 0.875, 1.0]}
    for m, values in success.items():
        for k, s in enumerate(values):
            _fake_run(tmp_path / "runs", m, k, s, (1 - s) / 2)
    r = CliRunner().invoke(app, ["table", "--runs", str(tmp_path), "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    with (tmp_path / "t" / "hypotheses.csv").open() as f:
        rows = {(row["hypothesis"], row["endpoint"]): row for row in csv.DictReader(f)}
    assert float(rows["H1", "success_rate"]["estimate"]) == pytest.approx(0.125)
    assert float(rows["H2", "collision_rate"]["estimate"]) == pytest.approx(-0.125)
    # shifted copies: the share is exactly (0.125) / (0.25) on both endpoints
    assert float(rows["H3", "success_rate"]["estimate"]) == pytest.approx(0.5)
    assert float(rows["H3", "collision_rate"]["estimate"]) == pytest.approx(0.5)
    md = (tmp_path / "t" / "hypotheses.md").read_text()
    assert "| H1 | DQN-YI - DQN | success % | 3 vs 3 | +12.50 |" in md
    # without DQN-oracle there is nothing to write
    _fake = tmp_path / "two"
    for m in ("DQN", "DQN-YI"):
        for k, s in enumerate(success[m]):
            _fake_run(_fake / "runs", m, k, s, (1 - s) / 2)
    r = CliRunner().invoke(app, ["table", "--runs", str(_fake), "--out", str(_fake)])
    assert r.exit_code == 0, r.output
    assert not (_fake / "hypotheses.md").exists()


def test_the_us101_design_tests_h1_h2_h5_in_one_holm_family_of_six():
    """With the aligned arms and the belief filter (docs/studies/us101.md): H1 DQN-YI-aligned -
    DQN, H2 DQN-oracle-aligned - DQN, H5 DQN-YI-belief-aligned - DQN-YI-aligned, each on success
    and collisions: six Welch tests (scipy's), Holm over the six (worked on them by hand); the
    belief's share of the oracle's value beside DQN-YI's."""
    base = [0.80, 0.82, 0.84, 0.86, 0.88]
    col = [0.12, 0.10, 0.09, 0.08, 0.05]
    arms = {"DQN": (base, col), "DQN-YI-aligned": ([s + 0.02 for s in base], col),
            "DQN-oracle-aligned": ([s + 0.10 for s in base], [c - 0.05 for c in col]),
            "DQN-YI-belief-aligned": ([s + 0.06 for s in base], col)}
    per_run = _per_run({m: s for m, (s, _) in arms.items()}, {m: c for m, (_, c) in arms.items()})
    per_run["DQN-YI"] = per_run["DQN"]  # a paper-design arm beside: the us101 design is chosen
    r = analyse(per_run)
    assert r["design"].belief == "DQN-YI-belief-aligned"
    got = [(t["hypothesis"], t["method"], t["reference"], t["endpoint"]) for t in r["tests"]]
    assert got == [(h, m, ref, e) for h, m, ref in (
        ("H1", "DQN-YI-aligned", "DQN"), ("H2", "DQN-oracle-aligned", "DQN"),
        ("H5", "DQN-YI-belief-aligned", "DQN-YI-aligned")) for e in ("success_rate",
                                                              "collision_rate")]
    for t in r["tests"]:
        if t["endpoint"] == "success_rate":
            a, b = arms[t["method"]][0], arms[t["reference"]][0]
            assert t["p"] == pytest.approx(ttest_ind(a, b, equal_var=False).pvalue)
    ps = [t["p"] for t in r["tests"]]
    m, order = len(ps), sorted(range(len(ps)), key=lambda i: ps[i])
    by_hand, running = [0.0] * m, 0.0
    for rank, i in enumerate(order):  # Holm: the k-th smallest times (6 - k), never decreasing
        running = max(running, min(1.0, (m - rank) * ps[i]))
        by_hand[i] = running
    assert [t["p_holm"] for t in r["tests"]] == pytest.approx(by_hand)
    assert set(r["verdicts"]) == {"H1", "H2", "H5"}
    # success: (YI - DQN) / (oracle - DQN) = 0.02 / 0.10; the belief's 0.06 / 0.10
    assert r["shares"]["DQN-YI-aligned"]["success_rate"]["estimate"] == pytest.approx(0.2)
    assert r["shares"]["DQN-YI-belief-aligned"]["success_rate"]["estimate"] == pytest.approx(0.6)
    from socialdrive.studies.learners.hypotheses import csv_rows, render_markdown

    md = render_markdown(r, preregistered=True)
    assert md.startswith("# H1-H5 (the pre-registration, docs/studies/us101.md)")
    assert render_markdown(r).startswith("# H1-H5, exploratory (the design of "
                                         "docs/studies/us101.md; these runs are not a "
                                         "pre-registered protocol's)")
    assert "over these six tests" in md and "(DQN-YI-belief-aligned - DQN) / " in md
    assert sum(row["hypothesis"] == "H3" for row in csv_rows(r)) == 4
    del per_run["DQN-YI-belief-aligned"]  # without the belief arm: the first experiment's
    assert analyse(per_run) is None  # design, whose DQN-oracle is missing
