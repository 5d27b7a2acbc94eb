"""`socialdrive reproduce --protocol/--preset/--seeds-for/--only-seeds/--max-runs`."""

import csv
import json
from collections import Counter

import pytest
from typer.testing import CliRunner

import socialdrive.studies.learners.reproduce as reproduce_mod
from socialdrive.cli import app
from socialdrive.studies.learners.protocols import seed_major
from socialdrive.studies.learners.reproduce import protocol_settings

runner = CliRunner()

#: the issue's protocols, written out again here (the reference the code is checked against)
INTERACTIVE = {"DQN": 20, "DQN-YI": 20, "DQN-oracle": 20, "DQN-history": 10, "DQN-YI+RES": 10,
               "Double DQN": 5, "Dueling DQN": 5, "D3QN": 5, "A2C": 5, "SB3 DQN": 3}
DENSE = {"DQN": 10, "DQN-YI": 10, "DQN-oracle": 10}
#: docs/studies/us101.md's protocols
US101 = {"DQN": 20, "DQN-YI-aligned": 20, "DQN-YI-belief-aligned": 20, "DQN-oracle-aligned": 20,
         "Double DQN": 10, "D3QN": 10, "A2C": 3, "SB3 DQN": 3}
DENSE_ALIGNED = {"DQN-oracle-aligned": 10}


def _job_ids(job):
    """The (method, seed) runs of a job of `reproduce` (a partial of run_job or of sb3_job: one
    run; of run_group_job: the seeds of a group)."""
    if job.func.__name__ == "sb3_job":
        return [("SB3 DQN", job.args[1])]
    if job.func.__name__ == "run_group_job":
        return [(s.method, s.seed) for s in job.args[0]]
    return [(job.args[0].method, job.args[0].seed)]


class Submitted(list):
    """The runs submitted, in order; `jobs`: each job's runs."""

    def __init__(self) -> None:
        super().__init__()
        self.jobs: list[list[tuple[str, int]]] = []


@pytest.fixture
def submitted(monkeypatch):
    """The jobs `reproduce` hands to its executor, in order (none is run)."""
    got = Submitted()

    def fake_run_jobs(jobs, n_procs, on_done=None, **kw):
        got.jobs.extend(_job_ids(j) for j in jobs)
        got.extend(run for j in jobs for run in _job_ids(j))
        return []

    monkeypatch.setattr(reproduce_mod, "run_jobs", fake_run_jobs)
    return got


@pytest.mark.parametrize("name,want,preset", [("interactive", INTERACTIVE, "interactive"),
                                              ("dense", DENSE, "dense"),
                                              ("us101", US101, "us101"),
                                              ("dense-aligned", DENSE_ALIGNED, "dense")])
def test_each_protocols_job_list(tmp_path, submitted, name, want, preset):
    r = runner.invoke(app, ["reproduce", "--protocol", name, "--group", "1", "--out",
                            str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert Counter(m for m, _ in submitted) == want
    assert len(submitted) == len(set(submitted)) == sum(want.values())
    # seed-major: seed 0 of every method in the protocol's order, then seed 1, ...
    assert [k for _, k in submitted] == sorted(k for _, k in submitted)
    assert submitted[:len(want)] == [(m, 0) for m in want]
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    assert protocol["protocol"] == name and protocol["preset"] == preset
    assert protocol["settings"]["env_config"] == {"preset": preset}
    assert protocol["settings"]["seeds_per_method"] == want
    assert protocol["progress"]["complete"] is False  # nothing ran (the fake executor)


def test_seeds_for_only_seeds_and_max_runs_pick_the_pieces(tmp_path, submitted):
    out = ["--out", str(tmp_path)]
    out += ["--group", "1"]  # one job per run: the jobs are the runs, in the plan's order
    r = runner.invoke(app, ["reproduce", "--protocol", "interactive", "--max-runs", "12"] + out)
    assert r.exit_code == 0, r.output
    assert submitted == [(m, 0) for m in INTERACTIVE] + [("DQN", 1), ("DQN-YI", 1)]
    assert "91 left for later" in r.output
    submitted.clear()
    # fewer DQN-YI runs than the protocol.json just written declares: --force to drop them
    r = runner.invoke(app, ["reproduce", "--protocol", "interactive", "--only-seeds", "5-9",
                            "--seeds-for", "DQN-YI=7", "--seeds-for", "SB3 DQN=6",
                            "--force"] + out)
    assert r.exit_code == 0, r.output
    assert "--force: dropping protocol.json runs DQN-YI seeds 7-19" in r.output
    # DQN-YI has seeds 0-6 now, SB3's check 0-5; the 5 seeds of the others are outside 5-9
    want = ([(m, 5) for m in ("DQN", "DQN-YI", "DQN-oracle", "DQN-history", "DQN-YI+RES",
                              "SB3 DQN")]
            + [(m, 6) for m in ("DQN", "DQN-YI", "DQN-oracle", "DQN-history", "DQN-YI+RES")]
            + [(m, k) for k in range(7, 10)
               for m in ("DQN", "DQN-oracle", "DQN-history", "DQN-YI+RES")])
    assert submitted == want
    assert protocol_settings("dense", {"DQN": 2}).seed_counts() == {**DENSE, "DQN": 2}
    assert seed_major({"a": 1, "b": 3, "c": 2}) == [("a", 0), ("b", 0), ("c", 0), ("b", 1),
                                                    ("c", 1), ("b", 2)]


def test_the_dense_follow_up_trains_with_its_reference_arms_trainer(tmp_path, submitted):
    """dense-aligned is compared with results/dense's DQN arm (torch): torch, whatever the
    default; another --update is refused."""
    assert protocol_settings("dense-aligned", out=tmp_path / "a").update == "torch"
    assert protocol_settings("us101", out=tmp_path / "b").update == "jax"
    r = runner.invoke(app, ["reproduce", "--protocol", "dense-aligned", "--update", "jax",
                            "--out", str(tmp_path / "c")])
    assert r.exit_code == 2 and "trains with the torch update" in r.output, r.output
    assert not submitted


def test_a_new_folder_trains_the_dqn_family_with_jax_in_groups_of_10(tmp_path, submitted):
    """The default: the JAX update, up to 10 seeds of a method of our loop per job (A2C's
    with torch; in the order of each group's first run), one seed per job for SB3's check;
    protocol.json says so. A folder whose protocol.json predates the setting (torch) keeps the torch trainer."""
    r = runner.invoke(app, ["reproduce", "--protocol", "interactive", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert Counter(m for m, _ in submitted) == INTERACTIVE
    groups = [(job[0][0], [k for _, k in job]) for job in submitted.jobs]
    assert groups[:len(INTERACTIVE)] == [(m, list(range(min(n, 10)))) if m != "SB3 DQN"
                                         else (m, [0]) for m, n in INTERACTIVE.items()]
    assert ("DQN", list(range(10, 20))) in groups and ("SB3 DQN", [2]) in groups
    assert all(len({m for m, _ in job}) == 1 for job in submitted.jobs)
    settings = json.loads((tmp_path / "protocol.json").read_text())["settings"]
    assert settings["update"] == "jax" and settings["group"] == 10
    # the same folder as protocol.json files written before the setting: torch, one per job
    for key in ("update", "group"):
        del settings[key]
    doc = json.loads((tmp_path / "protocol.json").read_text())
    (tmp_path / "protocol.json").write_text(json.dumps({**doc, "settings": settings}))
    submitted.clear()
    submitted.jobs.clear()
    r = runner.invoke(app, ["reproduce", "--protocol", "interactive", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert all(len(job) == 1 for job in submitted.jobs) and len(submitted) == 103
    assert "update" not in json.loads((tmp_path / "protocol.json").read_text())["settings"]


@pytest.mark.parametrize("args,needle", [
    (["--protocol", "nope"], "unknown protocol 'nope'"),
    (["--protocol", "dense", "--seeds", "3"], "drop --seeds"),
    (["--protocol", "dense", "--preset", "paper"], "drop --preset"),
    (["--protocol", "dense", "--config", '{"preset": "paper"}'], "not 'paper'"),
    (["--protocol", "dense", "--seeds-for", "SB3 DQN=3"], "not a method of protocol dense"),
    (["--protocol", "dense", "--seeds-for", "DQN=0"], "DQN=0"),
    (["--protocol", "dense", "--seeds-for", "DQN"], "METHOD=N"),
    (["--methods", "DQN", "--seeds-for", "DQN-YI=3"], "not a method of this run"),
    (["--only-seeds", "5-2"], "--only-seeds '5-2'"),
    (["--only-seeds", "a"], "--only-seeds 'a'"),
    (["--max-runs", "-1"], "--max-runs"),
    (["--preset", "nope"], "--preset"),
])
def test_bad_protocol_input_exits_2_naming_the_option(tmp_path, args, needle):
    # --max-runs 0: were the input taken, nothing would train (the test fails on exit code 0)
    safe = [] if "--max-runs" in args else ["--max-runs", "0"]
    r = runner.invoke(app, ["reproduce"] + args + safe + ["--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert needle in r.output
    assert not (tmp_path / "o" / "runs").exists()


def test_max_runs_stops_and_a_rerun_continues(tmp_path):
    out = tmp_path / "r"
    args = ["reproduce", "--preset", "interactive", "--config", '{"duration": 4}',
            "--methods", "DQN,DQN-oracle", "--seeds", "1", "--seeds-for", "DQN=2", "--no-sb3",
            "--no-highway-check", "--train-episodes", "3", "--eval-episodes", "4", "--jobs", "1",
            "--max-runs", "2", "--out", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    runs = out / "runs"
    assert sorted(p.parent.name + "/" + p.name for p in runs.glob("*/seed*")) == [
        "dqn-oracle/seed0", "dqn/seed0"]  # seed-major: seed 0 of both, not DQN's seed 1
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["progress"] == {"finished": 2, "runs": 3, "complete": False,
                                    "finished_per_method": {"DQN": 1, "DQN-oracle": 1}}
    assert protocol["preset"] == "interactive"
    assert json.loads((runs / "dqn" / "seed0" / "run.json").read_text())[
        "settings"]["env_config"] == {"preset": "interactive", "duration": 4}
    assert json.loads((runs / "dqn" / "seed0" / "eval_batch.json").read_text())[
        "settings"]["env_config"] == {"preset": "interactive", "duration": 4}
    with (out / "table2.csv").open() as f:
        assert [(row["method"], row["seed"]) for row in csv.DictReader(f)] == [
            ("DQN", "0"), ("DQN", "all"), ("DQN-oracle", "0"), ("DQN-oracle", "all")]
    assert "partial: 2 of 3 runs" in (out / "table2.md").read_text()
    assert not (out / "reward_curves.png").exists()
    before = {p: p.stat().st_mtime_ns for p in runs.rglob("*") if p.is_file()}
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "2 finished before, 1 to run now" in r.output
    assert {p: p.stat().st_mtime_ns for p in before} == before  # finished runs: not touched
    assert (runs / "dqn" / "seed1" / "policy.pt").is_file()
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["progress"]["complete"] is True
    assert (out / "reward_curves.png").is_file()
    with (out / "table2.csv").open() as f:
        assert [(row["method"], row["seed"]) for row in csv.DictReader(f)] == [
            ("DQN", "0"), ("DQN", "1"), ("DQN", "all"), ("DQN-oracle", "0"), ("DQN-oracle", "all")]
    # `socialdrive table` writes the same table (DQN-oracle in it, in the command's order)
    r = runner.invoke(app, ["table", "--runs", str(out), "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "t" / "table2.csv").read_bytes() == (out / "table2.csv").read_bytes()


def test_max_runs_also_splits_the_highway_env_check(tmp_path):
    """--max-runs counts the check's evaluations after the runs: 3 = both runs and one of the
    two evaluations; the rerun does the other and only then the curves are drawn."""
    out = tmp_path / "r"
    args = ["reproduce", "--preset", "interactive", "--config", '{"duration": 4}',
            "--methods", "DQN,DQN-oracle", "--seeds", "1", "--no-sb3", "--train-episodes", "3",
            "--eval-episodes", "4", "--jobs", "1", "--max-runs", "3", "--out", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    runs = out / "runs"
    checked = sorted(p.parent.parent.name for p in runs.glob("*/seed0/eval_highway.json"))
    assert len(checked) == 1, checked  # one of the two picks (seed 0 of each method)
    assert "  highway-env check 1 of 2: DQN seed 0 (4 episodes): success " in r.output
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["progress"]["finished"] == 2 and protocol["progress"]["complete"] is False
    assert protocol["progress"]["highway_check"] == {"evaluations": 2, "finished": 1}
    table = (out / "table2.md").read_text()
    assert "partial: highway-env check 1 of 2 evaluations" in table
    assert table.count("highway-env check, ") == 1  # the note of the evaluation on disk
    assert not (out / "reward_curves.png").exists()
    # `socialdrive table` on the folder says so too (its protocol.json records a check started)
    r = runner.invoke(app, ["table", "--runs", str(out), "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    assert "partial: highway-env check 1 of 2 evaluations" in (
        tmp_path / "t" / "table2.md").read_text()
    first = runs / checked[0] / "seed0" / "eval_highway.json"
    before = first.stat().st_mtime_ns
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "1 on disk before, 1 to run now" in r.output
    assert "  highway-env check 2 of 2: DQN-oracle seed 0 (4 episodes): success " in r.output
    assert first.stat().st_mtime_ns == before  # not evaluated again
    assert len(list(runs.glob("*/seed0/eval_highway.json"))) == 2
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["progress"]["complete"] is True
    assert protocol["progress"]["highway_check"] == {"evaluations": 2, "finished": 2}
    table = (out / "table2.md").read_text()
    assert "partial" not in table and table.count("highway-env check, ") == 2
    assert (out / "reward_curves.png").is_file()
    r = runner.invoke(app, ["table", "--runs", str(out), "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    assert "partial" not in (tmp_path / "t" / "table2.md").read_text()
