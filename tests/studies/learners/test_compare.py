"""`socialdrive compare`: the presets' tables side by side (studies/learners/compare.py)."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.stats import ttest_ind
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.runs.evaluate import METRICS
from socialdrive.runs.folder import EPISODE_FIELDS, method_slug
from tests.cli.refusal import refused

# per seed success rates (collision = 1 - success); worked by hand below
SUCCESS = {"DQN": [0.90, 0.92, 0.94], "DQN-YI": [0.95, 0.96, 0.97],
           "DQN-oracle": [0.97, 0.98, 0.99]}


def _row(method, seed, success, lo=None, hi=None):
    r = {"method": method, "seed": seed, "episodes": 100}
    for m in METRICS:
        v = {"success_rate": success, "collision_rate": 1 - success}.get(m, 0.0)
        r[m], r[f"{m}_lo"], r[f"{m}_hi"] = v, v if lo is None else lo, v if hi is None else hi
    if lo is not None:  # the pooled collision interval mirrors the success one
        r["collision_rate_lo"], r["collision_rate_hi"] = 1 - hi, 1 - lo
    return r


def _write_folder(folder, success=SUCCESS, ablation=None, runs=True):
    folder.mkdir(parents=True)
    rows = []
    for m, values in success.items():
        rows += [_row(m, k, v) for k, v in enumerate(values)]
        rows.append(_row(m, "all", float(np.mean(values)), 0.11, 0.99))  # pooled (as written)
    with (folder / "table2.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    if ablation:
        with (folder / "ablations.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows([_row("DQN", 0, 0.5), _row("DQN", "all", 0.5, 0.4, 0.6),
                         _row(ablation, 0, 0.25)])
    if runs:
        for m, values in success.items():
            for k in range(len(values)):
                d = folder / "runs" / method_slug(m) / f"seed{k}"
                d.mkdir(parents=True)
                with (d / "episodes.csv").open("w", newline="") as f:
                    w = csv.writer(f)
                    w.writerow(EPISODE_FIELDS)
                    for e in range(50):
                        w.writerow([e, 10 * e, e / 10 + k, 10, 0, 1, 30.0, "yield", 0.1])
    return folder


def _protocol_json(folder, protocol=None, preset=None):
    """A protocol.json as `reproduce` writes it (the keys `compare` reads)."""
    env = {} if preset is None else {"preset": preset}
    d = {"protocol": protocol, "preset": preset, "settings": {"env_config": env},
         "progress": {"finished": 3, "runs": 3, "complete": True}}
    if protocol is not None and preset is None:
        from socialdrive.studies.learners.protocols import PROTOCOLS

        d["preset"] = d["settings"]["env_config"]["preset"] = PROTOCOLS[protocol].preset
    (folder / "protocol.json").write_text(json.dumps(d))
    return folder


def _voi_csv(path, preset="interactive"):
    path.write_text("preset,oracle_success,best_blind,wary_success,voi_success,voi_lo,voi_hi,"
                    "episodes,revision\n"
                    f"{preset},97.86,wary,97.83,0.03,-0.12,0.18,10000,abc1234\n")
    return path


def test_tables_put_the_folders_numbers_beside_the_papers(tmp_path):
    a = _write_folder(tmp_path / "a", ablation="DQN-history")
    b = _write_folder(tmp_path / "b")
    (b / "hypotheses.csv").write_text("x\n")  # a protocol folder: pre-registered
    (b / "protocol.json").write_text('{"protocol": "interactive", "command": "socialdrive x", '
                                     '"revision": "r1", "progress": {"finished": 16, '
                                     '"runs": 103, "complete": false}}')
    out = tmp_path / "cmp"
    res = CliRunner().invoke(app, ["compare", "--results", f"paper={a}", "--results",
                                   f"interactive={b}", "--voi",
                                   f"interactive={_voi_csv(tmp_path / 'voi.csv')}",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    md = (out / "README.md").read_text()
    assert (f"- **interactive**: `{b.as_posix()}`, protocol `interactive`: 16 of 103 runs "
            f"(**partial**); tables by `socialdrive x` at `r1`") in md
    # DQN's pooled row as written (mean 0.92, interval 0.11..0.99), 3 seeds; the paper's 83.10
    assert "| DQN | 83.10 | 92.0 [11.0, 99.0] (3) | 92.0 [11.0, 99.0] (3) |" in md
    # collision: 1 - success; paper's DQN-YI collision 7.52
    assert "| DQN-YI | 7.52 | 4.0 [1.0, 89.0] (3) |" in md
    # the ablation only in ablations.csv: one seed, its own row; DQN not taken twice
    assert "| DQN-history |  | 25.0 [25.0, 25.0] (1) |  |" in md
    assert md.count("| DQN | 83.10") == 1
    # a VOI file written before the planners: voi_planner "not run"
    assert ("| interactive | 10000 | 97.86 | wary | 97.83 | +0.03 [-0.12, +0.18] | not run | "
            "`abc1234` |") in md
    assert "| paper | | | | | not given (--voi) | | |" in md
    # H1 on success: mean(YI) - mean(DQN) = 0.96 - 0.92 = +4.00 points, Welch 95 % by scipy
    ci = ttest_ind(SUCCESS["DQN-YI"], SUCCESS["DQN"], equal_var=False).confidence_interval()
    assert (f"| paper | exploratory | H1: DQN-YI - DQN | 3 vs 3 | +4.00 [{100 * ci.low:+.2f}, "
            f"{100 * ci.high:+.2f}] |") in md
    assert "| interactive | pre-registered | H2: DQN-oracle - DQN | 3 vs 3 | +6.00 [" in md
    # H3 on success: (0.96 - 0.92) / (0.98 - 0.92) = 0.667
    assert "interactive (pre-registered): H3 on success = 0.67 [" in md
    for name in ("seed_spread.png", "reward_curves.png"):
        with Image.open(out / name) as im:
            assert im.size[0] > 600 and im.getextrema() != ((255, 255),) * len(im.getbands())


def test_reward_curve_returns_are_the_episode_logs(tmp_path):
    from socialdrive.studies.learners.compare import curve_returns, read_preset

    p = read_preset("x", _write_folder(tmp_path / "x"))
    r = curve_returns(p)
    assert list(r) == ["DQN", "DQN-YI", "DQN-oracle"] and len(r["DQN"]) == 3
    np.testing.assert_allclose(r["DQN"][2], np.arange(50) / 10 + 2)  # seed 2's returns


@pytest.mark.parametrize(("make", "args", "needle"), [
    (lambda t: None, ["--results", "paper={t}/nowhere"], "table2.csv"),
    (lambda t: _write_folder(t / "a"), ["--results", "paper"], "want NAME=PATH"),
    (lambda t: _write_folder(t / "a"), ["--results", "p={t}/a", "--results", "p={t}/a"],
     "given twice"),
    (lambda t: _write_folder(t / "a"), ["--results", "p={t}/a", "--voi", "q={t}/v.csv"],
     "no --results of that name"),
    (lambda t: _write_folder(t / "a"), ["--results", "p={t}/a", "--voi", "p={t}/v.csv"],
     "v.csv"),
    (lambda t: (_write_folder(t / "a"), (t / "v.csv").write_bytes(b"\x89PNG\r\n\x1a\n\0\0")),
     ["--results", "p={t}/a", "--voi", "p={t}/v.csv"],
     "v.csv: not a `socialdrive voi --csv` file (not CSV text"),
])
def test_bad_input_is_refused(tmp_path, make, args, needle):
    make(tmp_path)
    args = [a.format(t=tmp_path) for a in args]
    refused(["compare", *args, "--out", str(tmp_path / "cmp")], needle, absent="wrote")


def test_out_may_not_be_an_input_folder(tmp_path):
    a = _write_folder(tmp_path / "a")
    refused(["compare", "--results", f"p={a}", "--out", str(a)], "never overwrites an input",
            absent="wrote")


def test_a_bad_number_names_file_and_line(tmp_path):
    a = _write_folder(tmp_path / "a", runs=False)
    text = (a / "table2.csv").read_text().splitlines()
    cells = text[2].split(",")
    cells[3] = "lots"
    text[2] = ",".join(cells)
    (a / "table2.csv").write_text("\n".join(text) + "\n")
    refused(["compare", "--results", f"p={a}", "--out", str(tmp_path / "c")],
            "table2.csv, line 3", "'lots'", absent="wrote")


def test_holm_over_every_preregistered_test(tmp_path):
    from socialdrive.studies.learners.compare import read_preset, render_markdown
    from socialdrive.studies.learners.hypotheses import analyse, holm

    a, b = _write_folder(tmp_path / "a", runs=False), _write_folder(
        tmp_path / "b", {"DQN": [0.9, 0.8, 0.85], "DQN-YI": [0.8, 0.9, 0.7],
                         "DQN-oracle": [0.95, 0.9, 0.99]}, runs=False)
    for f, name in ((a, "interactive"), (b, "dense")):
        _protocol_json(f, name)
    presets = [read_preset("a", a), read_preset("b", b)]
    md = render_markdown(presets, "h")
    p = [t["p"] for q in presets for t in analyse(q.per_seed)["tests"]]
    assert len(p) == 8
    # Holm by hand: sorted p times (8 - rank), running maximum, capped at 1
    order = np.argsort(p)
    by_hand = np.empty(8)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (8 - rank) * p[i]))
        by_hand[i] = running
    np.testing.assert_allclose(holm(p), by_hand)
    rows = [r for r in md.splitlines() if r.startswith("| a | H") or r.startswith("| b | H")]
    rows = [r for r in rows if r.count("|") == 7]
    assert [float(r.split("|")[-2]) for r in rows] == pytest.approx(by_hand, abs=6e-5)
    one = render_markdown(presets[:1], "h")  # one preset: no table over all
    assert "over all" not in one


def test_a_us101_folder_is_read_with_its_own_design_h1_h2_h5_holm_over_six(tmp_path):
    """A folder of the us101 protocol: H1 and H2 of the aligned arms against DQN and H5 (the
    belief method against DQN-YI-aligned), labelled so; Holm over its six tests by hand from
    scipy's Welch p; not pooled into the first pre-registration's Holm over all presets."""
    from socialdrive.studies.learners.compare import read_preset, render_markdown

    us = {"DQN": [0.90, 0.92, 0.94], "DQN-YI-aligned": [0.91, 0.95, 0.96],
          "DQN-oracle-aligned": [0.97, 0.98, 0.99], "DQN-YI-belief-aligned": [0.93, 0.97, 0.99]}
    u = _protocol_json(_write_folder(tmp_path / "u", us, runs=False), "us101")
    i = _protocol_json(_write_folder(tmp_path / "i", runs=False), "interactive")
    md = render_markdown([read_preset("i", i), read_preset("u", u)], "h")
    pairs = (("H1", "DQN-YI-aligned", "DQN"), ("H2", "DQN-oracle-aligned", "DQN"),
             ("H5", "DQN-YI-belief-aligned", "DQN-YI-aligned"))
    p = []
    for _, a, b in pairs:  # success, then collision (1 - success): the same p
        for sign in (1, -1):
            x, y = (np.asarray(us[m]) if sign > 0 else 1 - np.asarray(us[m]) for m in (a, b))
            p.append(ttest_ind(x, y, equal_var=False).pvalue)
    order, running, holm6 = np.argsort(p), 0.0, np.empty(6)
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (6 - rank) * p[k]))
        holm6[k] = running
    for n, (hyp, a, b) in enumerate(pairs):
        d = 100 * (np.mean(us[a]) - np.mean(us[b]))
        ci = ttest_ind(us[a], us[b], equal_var=False).confidence_interval()
        row = (f"| u | pre-registered | {hyp}: {a} - {b} | 3 vs 3 | {d:+.2f} "
               f"[{100 * ci.low:+.2f}, {100 * ci.high:+.2f}] | {holm6[2 * n]:.3f} |")
        assert row in md, row
    assert "- u (pre-registered): H3 on success = " in md
    assert "- u (pre-registered): H3 (DQN-YI-belief-aligned) on success = " in md
    assert "over all" not in md  # one preset of the first design: no table over all
    assert "| u | H" not in md


def test_source_line_says_the_highway_env_checks_progress():
    from types import SimpleNamespace

    from socialdrive.studies.learners.compare import _source
    progress = {"finished": 103, "runs": 103, "complete": False,
                "highway_check": {"evaluations": 20, "finished": 7}}
    p = SimpleNamespace(name="interactive", folder=Path("results/interactive"),
                        protocol={"protocol": "interactive", "progress": progress})
    assert _source(p) == ("- **interactive**: `results/interactive`, protocol `interactive`: "
                          "103 of 103 runs (highway-env check 7 of 20 evaluations, **partial**)")
    progress.update(complete=True, highway_check={"evaluations": 20, "finished": 20})
    assert _source(p).endswith("103 of 103 runs (complete)")


def test_preregistered_is_the_protocols_fact_not_the_folders_files(tmp_path):
    """A folder is pre-registered when its protocol.json names a protocol recorded so in
    `protocols.PROTOCOLS`; hypotheses.csv in the folder (which `table` writes into any results
    folder with DQN, DQN-YI and DQN-oracle) changes nothing."""
    from socialdrive.studies.learners.compare import read_preset

    plain = _write_folder(tmp_path / "plain", runs=False)
    (plain / "hypotheses.csv").write_text("x\n")
    assert not read_preset("p", plain).preregistered
    proto = _protocol_json(_write_folder(tmp_path / "proto", runs=False), "dense")
    assert read_preset("d", proto).preregistered
    # `reproduce` without --protocol writes protocol.json with protocol null: exploratory
    assert not read_preset("q", _protocol_json(_write_folder(tmp_path / "q", runs=False),
                                              None, "dense")).preregistered
    mine = _protocol_json(_write_folder(tmp_path / "mine", runs=False), "nowhere", "dense")
    with pytest.raises(ValueError, match="protocol 'nowhere' is not a known protocol"):
        read_preset("m", mine)


def test_compare_is_the_same_before_and_after_table_writes_into_a_results_folder(tmp_path):
    """The committed paper folder (runs before the pre-registration) beside the two protocol
    folders: `socialdrive table --runs P --out P` writes hypotheses.md/.csv into P; compare's
    tables (the pre-registered labels, Holm over 8 tests) are the same before and after."""
    from socialdrive.studies.learners.compare import read_preset, render_markdown
    from socialdrive.studies.learners.table import write_run_tables

    root = Path(__file__).resolve().parents[3] / "results"
    paper = tmp_path / "paper"
    shutil.copytree(root, paper, ignore=lambda d, names: [
        n for n in names if n in ("tb", "checkpoint.pt") or (
            Path(d) == root and n not in ("runs", "table2.csv", "ablations.csv",
                                          "protocol.json"))])
    assert not (paper / "hypotheses.csv").exists()

    def tables():
        presets = [read_preset("paper", paper), read_preset("interactive", root / "interactive"),
                   read_preset("dense", root / "dense")]
        return render_markdown(presets, "header")

    before = tables()
    write_run_tables(paper, paper)
    assert (paper / "hypotheses.csv").is_file()  # what `table` leaves there
    after = tables()
    assert after == before
    assert "over all 8 tests of the presets pre-registered with H1-H3" in after
    assert "| paper | exploratory | H1" in after and "| dense | pre-registered | H2" in after


def test_a_voi_of_another_preset_is_refused(tmp_path):
    dense = _protocol_json(_write_folder(tmp_path / "d", runs=False), "dense")
    refused(["compare", "--results", f"dense={dense}", "--voi",
             f"dense={_voi_csv(tmp_path / 'v.csv', 'interactive')}", "--out",
             str(tmp_path / "cmp")], "a VOI of preset 'interactive'", "'dense'", absent="wrote")
    # no protocol.json: the preset of the run manifests (none set: the paper world)
    paper = _write_folder(tmp_path / "p")
    run = paper / "runs" / "dqn" / "seed0" / "run.json"
    run.write_text(json.dumps({"settings": {"env_config": {}}, "status": "done"}))
    refused(["compare", "--results", f"paper={paper}", "--voi",
             f"paper={_voi_csv(tmp_path / 'w.csv', 'dense')}", "--out", str(tmp_path / "c2")],
            "a VOI of preset 'dense'", "'paper'", absent="wrote")
    res = CliRunner().invoke(app, ["compare", "--results", f"paper={paper}", "--voi",
                                   f"paper={_voi_csv(tmp_path / 'x.csv', 'paper')}", "--out",
                                   str(tmp_path / "c3")])
    assert res.exit_code == 0, res.output


def test_a_voi_beside_a_folder_of_unknown_preset_is_refused(tmp_path):
    bare = _write_folder(tmp_path / "b", runs=False)
    refused(["compare", "--results", f"b={bare}", "--voi", f"b={_voi_csv(tmp_path / 'v.csv')}",
             "--out", str(tmp_path / "cmp")], "cannot tell the preset", absent="wrote")


def _evaluation(run_dir, backend, success, episodes):
    """An eval_<backend>.json of the run's policy file (collision = 1 - success, Wilson)."""
    from socialdrive.intervals import wilson
    from socialdrive.runs.folder import file_sha256

    policy = run_dir / "policy.pt"
    if not policy.is_file():
        policy.write_bytes(run_dir.as_posix().encode())
    summary = {"episodes": episodes}
    for name, v in (("success_rate", success), ("collision_rate", 1 - success)):
        lo, hi = wilson(round(v * episodes), episodes)
        summary.update({name: v, f"{name}_lo": lo, f"{name}_hi": hi})
    (run_dir / f"eval_{backend}.json").write_text(json.dumps({
        "settings": {"episodes": episodes, "policy_sha256": file_sha256(policy)},
        "summary": summary}))


def test_the_highway_env_check_section_pools_the_folders_evaluations(tmp_path):
    """DQN's worst (seed 0) and best (seed 2) seeds checked: success 0.80 of 1000 on
    highway-env vs 0.78 of 5000 on batch, 0.95 of 2000 vs 0.96 of 5000 -> mean +0.50 points,
    half-width 1.96 sqrt(0.8*0.2/1000 + 0.78*0.22/5000 + 0.95*0.05/2000 + 0.96*0.04/5000) / 2
    = 1.47; collision (1 - success) the mirror. One folder with a single evaluation, one with
    none; an evaluation outside the picks (DQN seed 1) is not the check's."""
    a = _write_folder(tmp_path / "a")
    dqn = a / "runs" / "dqn"
    for seed, (hw, n, batch) in {0: (0.80, 1000, 0.78), 2: (0.95, 2000, 0.96)}.items():
        _evaluation(dqn / f"seed{seed}", "highway", hw, n)
        _evaluation(dqn / f"seed{seed}", "batch", batch, 5000)
    _evaluation(dqn / "seed1", "highway", 0.10, 1000)
    _evaluation(dqn / "seed1", "batch", 0.90, 5000)
    b = _write_folder(tmp_path / "b")
    _evaluation(b / "runs" / "dqn-oracle" / "seed0", "highway", 0.97, 500)
    _evaluation(b / "runs" / "dqn-oracle" / "seed0", "batch", 0.80, 5000)
    c = _write_folder(tmp_path / "c")
    out = tmp_path / "cmp"
    res = CliRunner().invoke(app, ["compare", "--results", f"paper={a}", "--results",
                                   f"interactive={b}", "--results", f"dense={c}",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    md = (out / "README.md").read_text()
    assert ("| paper | 2 | 2 of 2 | +0.50 [-0.97, +1.97], 1 of 2 | -0.50 [-1.97, +0.97], 1 of 2 "
            "|") in md
    assert "| interactive | 1 | 0 of 1 | one evaluation | one evaluation |" in md
    assert "| dense | none on disk | | | |" in md
