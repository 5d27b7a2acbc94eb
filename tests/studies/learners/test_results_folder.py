"""A results folder has one writer for its whole life (`reproduce`, `table --out`, `compare
--out`, and a `voi-map` its map); every output of a command comes from one state of the runs,
written together; a rerun that would drop what the folder's outputs hold refuses without
--force. The runs are faked on disk (a job writes a policy file, run.json, an episode log and an
evaluation under the job's own settings): nothing is trained."""

from __future__ import annotations

import csv
import fcntl
import json
import os
from contextlib import contextmanager
from pathlib import Path

import pytest
from typer.testing import CliRunner

import socialdrive.studies.learners.reproduce as reproduce_mod
from socialdrive.cli import app
from socialdrive.runs.evaluate import METRICS
from socialdrive.runs.folder import RunFiles, file_sha256
from socialdrive.runs.run import eval_key as _eval_key
from tests.cli.refusal import refused
from tests.studies.learners.test_compare import _write_folder

runner = CliRunner()
#: success rate of a (method, seed): the three methods apart, the seeds spread
SUCCESS = {"DQN": 0.5, "DQN-YI": 0.625, "DQN-oracle": 0.75}
REPRODUCE = ["reproduce", "--methods", "DQN,DQN-YI,DQN-oracle", "--no-sb3",
             "--no-highway-check", "--train-episodes", "3", "--eval-episodes", "4", "--jobs", "1"]


def _fake_run(runs_dir, method, seed, settings=None, ev=None, episodes=3):
    """A finished run folder as a job leaves it: under `settings` (a TrainSettings) and `ev`
    (its EvalSettings) `reproduce` takes it for finished; without them `table` reads it."""
    files = RunFiles(runs_dir, method, seed)
    files.dir.mkdir(parents=True, exist_ok=True)
    files.policy.write_bytes(f"{method} {seed}".encode())
    files.write_manifest({"method": method, "status": "done", "episodes": episodes,
                          "wall_s": 1.0, "settings": settings.to_dict() if settings else
                          {"episodes": episodes}})
    files.write_episodes([{"episode": e, "env_steps": 10 * e, "return": e + seed, "length": 10,
                           "crashed": 0, "success": 1, "avg_speed": 30.0,
                           "tv_intention": "yielding", "wall_s": 0.1} for e in range(episodes)])
    s = SUCCESS.get(method, 0.6) + seed / 16
    summary = {"episodes": 4}
    for m in METRICS:
        v = {"success_rate": s, "collision_rate": (1 - s) / 2,
             "neither_rate": (1 - s) / 2}.get(m, 1.0)
        summary.update({m: v, f"{m}_lo": v, f"{m}_hi": v})
    key = (_eval_key(ev, settings.model, file_sha256(files.policy)) if ev is not None else
           {"episodes": 4, "policy_sha256": file_sha256(files.policy)})
    files.eval_file("batch").write_text(json.dumps({"method": method, "settings": key,
                                                    "summary": summary}))


@pytest.fixture
def fake_jobs(monkeypatch):
    """`reproduce`'s executor replaced: each job leaves its run folder finished (nothing is
    trained); the case studies (which load the policies) are not drawn. Yields the jobs run."""
    ran = []

    def run_jobs(jobs, n_procs, on_done=None, **kw):
        for job in jobs:
            first, runs_dir, ev = job.args[:3]
            for settings in first if isinstance(first, list) else [first]:  # a group's seeds
                _fake_run(runs_dir, settings.method, settings.seed, settings, ev)
                ran.append((settings.method, settings.seed))
        return []

    monkeypatch.setattr(reproduce_mod, "run_jobs", run_jobs)
    monkeypatch.setattr(reproduce_mod, "_cases", lambda *a: {"drawn": True})
    return ran


@contextmanager
def held(lock_file: Path, pid: int = 4242):
    """Another holder of a lock file (an open file of its own, as another process has)."""
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock_file, os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.write(fd, f"{pid}\n".encode())
        yield
    finally:
        os.close(fd)


def _is_locked(lock_file: Path) -> bool:
    fd = os.open(lock_file, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def _rows(path):
    with path.open() as f:
        return [(r["method"], r["seed"]) for r in csv.DictReader(f)]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_reproduce_holds_the_folder_for_its_whole_life(tmp_path, fake_jobs, monkeypatch):
    """The issue's two `reproduce` on one --out: while the first runs its jobs the folder's
    lock is held (by its pid), and a second one is refused at once, writing nothing."""
    out = tmp_path / "r"
    lock = out / ".lock"
    seen = []
    real = reproduce_mod.run_jobs

    def jobs_then_look(jobs, n_procs, on_done=None, **kw):
        seen.append((lock.exists() and _is_locked(lock),
                     lock.read_text().strip() if lock.exists() else None))
        return real(jobs, n_procs, on_done, **kw)

    monkeypatch.setattr(reproduce_mod, "run_jobs", jobs_then_look)
    r = runner.invoke(app, [*REPRODUCE, "--seeds", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert seen == [(True, str(os.getpid()))]
    assert not lock.exists()  # released and removed at the end
    before = _snapshot(out)
    with held(lock, pid=4242):
        refused([*REPRODUCE, "--seeds-for", "DQN=4", "--only-seeds", "2-2", "--out", str(out)],
                f"{out} is in use: another process (pid 4242) is writing this results folder",
                absent="runs (")
        assert _snapshot(out) == {**before, ".lock": b"4242\n"}  # only the other's lock
    assert len(fake_jobs) == 6  # no job of the second


@pytest.mark.parametrize("command", ["table", "compare", "voi-map"])
def test_every_writer_of_a_results_folder_or_map_refuses_a_held_one(tmp_path, command):
    src = _write_folder(tmp_path / "src")
    for method in SUCCESS:
        for seed in range(3):
            _fake_run(src / "runs", method, seed)
    out = tmp_path / "out"
    args, lock, what = {
        "table": (["table", "--runs", str(src), "--out", str(out)], out / ".lock",
                  "this results folder"),
        "compare": (["compare", "--results", f"a={src}", "--out", str(out)], out / ".lock",
                    "this results folder"),
        "voi-map": (["voi-map", "--axis", "tv_count=1", "--episodes", "2", "--out",
                     str(out / "m.csv")], out / ".m.csv.lock", "this map"),
    }[command]
    with held(lock, pid=31337):
        refused(args, "is in use: another process (pid 31337)", what, absent="wrote")
    assert [p.name for p in out.iterdir()] == [lock.name]  # nothing beside the other's lock


def test_a_rerun_with_fewer_seeds_is_refused_and_force_drops_them_and_the_hypotheses(
        tmp_path, fake_jobs):
    out = tmp_path / "r"
    r = runner.invoke(app, [*REPRODUCE, "--seeds", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert (out / "hypotheses.csv").is_file() and (out / "reward_curves.png").is_file()
    before = _snapshot(out)
    fewer = [*REPRODUCE, "--seeds", "2", "--seeds-for", "DQN=1", "--out", str(out)]
    refused(fewer, f"--out {out} holds results this rerun would drop: table2.csv rows DQN seed 1",
            "hypotheses.md/.csv (H1-H3 need DQN, DQN-YI, DQN-oracle with 2 seeds",
            "protocol.json runs DQN seed 1 (DQN x 2 there, x 1 here)", "--force", absent="runs (")
    assert _snapshot(out) == before  # refused before anything: every output as it was
    r = runner.invoke(app, [*fewer, "--force"])
    assert r.exit_code == 0, r.output
    assert _rows(out / "table2.csv") == [("DQN", "0"), ("DQN", "all"), ("DQN-YI", "0"),
                                         ("DQN-YI", "1"), ("DQN-YI", "all"), ("DQN-oracle", "0"),
                                         ("DQN-oracle", "1"), ("DQN-oracle", "all")]
    assert not (out / "hypotheses.md").exists() and not (out / "hypotheses.csv").exists()
    assert f"removed {out / 'hypotheses.md'}" in r.output
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["settings"]["seeds_per_method"]["DQN"] == 1
    assert protocol["progress"]["complete"] is True
    assert (out / "runs" / "dqn" / "seed1" / "run.json").is_file()  # the run stays on disk


def test_a_piece_with_more_seeds_writes_every_output_from_one_state(tmp_path, fake_jobs):
    """DQN x 2 complete, then DQN x 4 with only seed 2 run: protocol.json, table2 and the
    hypotheses all say 7 of 8 runs with three DQN seeds; the reward curves of the 6 runs go."""
    out = tmp_path / "r"
    r = runner.invoke(app, [*REPRODUCE, "--seeds", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*REPRODUCE, "--seeds", "2", "--seeds-for", "DQN=4", "--only-seeds",
                            "2-2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    progress = json.loads((out / "protocol.json").read_text())["progress"]
    assert (progress["finished"], progress["runs"], progress["complete"]) == (7, 8, False)
    assert progress["finished_per_method"]["DQN"] == 3
    assert "**partial: 7 of 8 runs of the protocol finished**" in (out / "table2.md").read_text()
    assert [k for m, k in _rows(out / "table2.csv") if m == "DQN"] == ["0", "1", "2", "all"]
    with (out / "hypotheses.csv").open() as f:
        assert {r["n_seeds_dqn"] for r in csv.DictReader(f) if r["hypothesis"] != "H3"} == {"3"}
    assert "partial: 7 of 8" in (out / "hypotheses.md").read_text()
    assert not (out / "reward_curves.png").exists()  # of DQN x 2; drawn again once complete
    assert json.loads((out / "protocol.json").read_text())["cases"] == {}


def test_table_refuses_to_drop_rows_its_out_holds_and_removes_stale_hypotheses(tmp_path):
    res = tmp_path / "res"
    for method in SUCCESS:
        for seed in range(2):
            _fake_run(res / "runs", method, seed)
    r = runner.invoke(app, ["table", "--runs", str(res), "--out", str(res)])
    assert r.exit_code == 0, r.output
    assert (res / "hypotheses.md").is_file()
    r = runner.invoke(app, ["table", "--runs", str(res), "--out", str(res)])  # nothing dropped
    assert r.exit_code == 0, r.output
    for f in (RunFiles(res / "runs", "DQN-oracle", 1).dir).iterdir():
        f.unlink()  # one run of DQN-oracle gone from disk
    before = _snapshot(res)
    refused(["table", "--runs", str(res), "--out", str(res)],
            "ablations.csv rows DQN-oracle seed 1", "hypotheses.md/.csv", "--force",
            absent="wrote")
    assert _snapshot(res) == before
    r = runner.invoke(app, ["table", "--runs", str(res), "--out", str(res), "--force"])
    assert r.exit_code == 0, r.output
    assert ("DQN-oracle", "1") not in _rows(res / "ablations.csv")  # an ablation here
    assert not (res / "hypotheses.md").exists() and not (res / "hypotheses.csv").exists()


def _compare(out, *folders, extra=()):
    return runner.invoke(app, ["compare", *(a for i, f in enumerate(folders)
                                            for a in ("--results", f"p{i}={f}")),
                               "--out", str(out), *extra])


def test_compare_reads_every_input_before_it_writes_anything(tmp_path):
    good = _write_folder(tmp_path / "good")
    bare = _write_folder(tmp_path / "bare", runs=False)  # table2.csv, no runs/
    out = tmp_path / "cmp"
    refused(["compare", "--results", f"p0={good}", "--results", f"p1={bare}", "--out", str(out)],
            f"--results p1={bare}", "episodes.csv", "runs/", absent="wrote")
    assert not out.exists()  # nothing written, not even the folder
    r = _compare(out, good)
    assert r.exit_code == 0, r.output
    before = _snapshot(out)
    assert sorted(before) == ["README.md", "reward_curves.png", "seed_spread.png"]
    refused(["compare", "--results", f"p0={good}", "--results", f"p1={bare}", "--out", str(out)],
            "runs/", absent="wrote")
    assert _snapshot(out) == before  # the earlier comparison whole: no new README beside it


def test_compare_removes_the_files_of_its_set_the_new_comparison_does_not_draw(tmp_path):
    out = tmp_path / "cmp"
    r = _compare(out, _write_folder(tmp_path / "a"))
    assert r.exit_code == 0, r.output
    assert (out / "reward_curves.png").is_file()
    # no DQN, DQN-YI or DQN-oracle: no reward curves (and no runs/ needed for them)
    blind = _write_folder(tmp_path / "b", {"A2C": [0.5, 0.6], "D3QN": [0.7, 0.8]}, runs=False)
    r = _compare(out, blind)
    assert r.exit_code == 0, r.output
    assert not (out / "reward_curves.png").exists()
    assert "reward_curves.png" not in (out / "README.md").read_text()
    assert f"removed {out / 'reward_curves.png'}" in r.output


def test_compare_refuses_to_drop_a_preset_or_a_readme_not_its_own(tmp_path):
    a, b = (_write_folder(tmp_path / name, {"A2C": [0.5, 0.6]}, runs=False) for name in "ab")
    out = tmp_path / "cmp"
    r = _compare(out, a, b)
    assert r.exit_code == 0, r.output
    before = _snapshot(out)
    refused(["compare", "--results", f"p0={a}", "--out", str(out)],
            f"--out {out} holds a comparison of p0, p1; this one would drop p1", "--force",
            absent="wrote")
    assert _snapshot(out) == before
    r = _compare(out, a, b)  # the same presets again: no --force needed
    assert r.exit_code == 0, r.output
    r = _compare(out, a, extra=["--force"])
    assert r.exit_code == 0, r.output
    assert "**p1**" not in (out / "README.md").read_text()
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "README.md").write_text("# What the case studies show\n")
    refused(["compare", "--results", f"p0={a}", "--out", str(notes)],
            "its README.md is not a comparison's", absent="wrote")
    assert (notes / "README.md").read_text() == "# What the case studies show\n"


def test_hypotheses_say_preregistered_only_for_a_preregistered_protocols_runs(
        tmp_path, fake_jobs, monkeypatch):
    """The same tests on runs of no protocol are titled exploratory; a pre-registered
    protocol's runs (reproduce --protocol, or table on a folder whose protocol.json names it)
    get the pre-registration's title."""
    plain = tmp_path / "plain"
    r = runner.invoke(app, [*REPRODUCE, "--seeds", "2", "--out", str(plain)])
    assert r.exit_code == 0, r.output
    first = (plain / "hypotheses.md").read_text().splitlines()[0]
    assert first.startswith("# H1-H3, exploratory (the design of docs/studies/preregistered.md")
    assert "the pre-registration," not in first
    dense = tmp_path / "dense"
    monkeypatch.setattr(reproduce_mod, "_preset_cases", lambda *a: {"drawn": True})
    r = runner.invoke(app, ["reproduce", "--protocol", "dense", "--seeds-for", "DQN=2",
                            "--seeds-for", "DQN-YI=2", "--seeds-for", "DQN-oracle=2",
                            "--no-highway-check", "--train-episodes", "3", "--eval-episodes",
                            "4", "--jobs", "1", "--group", "1", "--out", str(dense)])
    assert r.exit_code == 0, r.output
    md = (dense / "hypotheses.md").read_text()
    assert md.startswith("# H1-H3 (the pre-registration, docs/studies/preregistered.md)")
    assert "Pre-registered rule: supported" in md
    # table from the run folders: the runs' protocol.json decides, not the command
    for src, want in ((plain, "# H1-H3, exploratory"), (dense, "# H1-H3 (the pre-registration")):
        out = tmp_path / f"table_{src.name}"
        r = runner.invoke(app, ["table", "--runs", str(src), "--out", str(out)])
        assert r.exit_code == 0, r.output
        assert (out / "hypotheses.md").read_text().startswith(want)
    (dense / "protocol.json").write_text(json.dumps({"protocol": "dense", "preset": "paper"}))
    refused(["table", "--runs", str(dense), "--out", str(tmp_path / "t2")],
            f"{dense / 'protocol.json'}: protocol 'dense' on preset 'paper'", absent="wrote")
