import csv
import dataclasses
import json

import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.studies.learners.reproduce import ReproduceSettings, reproduce
from tests.envs import FAST_ENV

runner = CliRunner()


def test_reproduce_writes_every_output_and_resumes(tmp_path, intent_model_path):
    s = ReproduceSettings(out=tmp_path, methods=("DQN", "DQN-YI"), seeds=2, train_episodes=3,
                          eval_episodes=4, eval_num_envs=2, jobs=1, checkpoint_every=2,
                          model=str(intent_model_path), env_config=FAST_ENV)
    protocol = reproduce(s, log=lambda *_: None)
    for name in ("table2.csv", "table2.md", "reward_curves.png", "case1.png", "case2.png",
                 "case1.gif", "case2.gif", "protocol.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    with (tmp_path / "table2.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["seed"]) for r in rows] == [
        ("DQN", "0"), ("DQN", "1"), ("DQN", "all"), ("DQN-YI", "0"), ("DQN-YI", "1"),
        ("DQN-YI", "all"), ("SB3 DQN", "0"), ("SB3 DQN", "1"), ("SB3 DQN", "all")]
    assert all(int(float(r["episodes"])) == 4 for r in rows if r["seed"] != "all")
    assert set(protocol["cases"]) == {"case1", "case2"}
    md = (tmp_path / "table2.md").read_text()
    assert "| DQN-YI | " in md.split("Difference from DQN")[1]
    assert "| SB3 DQN | " in md.split("By the TV's hidden intention")[0]
    assert "highway-env check, SB3 DQN" not in md  # the check covers the table's methods
    before = (tmp_path / "runs" / "dqn" / "seed0" / "eval_highway.json").read_text()
    # everything is reused (the case studies, drawn again on every call, are not redrawn: 4 s)
    reproduce(dataclasses.replace(s, cases=False), log=lambda *_: None)
    assert (tmp_path / "runs" / "dqn" / "seed0" / "eval_highway.json").read_text() == before
    # `socialdrive table` writes the same tables from the run folders alone
    r = runner.invoke(app, ["table", "--runs", str(tmp_path), "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "t" / "table2.csv").read_bytes() == (tmp_path / "table2.csv").read_bytes()
    assert ((tmp_path / "t" / "table2.md").read_text().splitlines()[5:]
            == (tmp_path / "table2.md").read_text().splitlines()[5:])


@pytest.mark.parametrize("args,needle", [
    (["train", "--method", "DQN-XL"], "unknown method"),
    (["train", "--method", "DQN", "--backend", "carla"], "unknown backend"),
    (["train", "--method", "DQN", "--hp", "{bad"], "--hp"),
    (["train", "--method", "DQN", "--hp", '{"gamma": 2}'], "gamma"),
    (["train", "--method", "DQN", "--config", '{"preset": "nope"}'], "preset"),
    (["evaluate", "--policy", "missing.pt", "--method", "DQN"], "missing.pt"),
    (["reproduce", "--methods", "DQN,Nope", "--quick"], "Nope"),
    (["reproduce", "--quick", "--checkpoint-every", "0"], "checkpoint_every"),
])
def test_bad_input_exits_2_with_a_clear_message(tmp_path, args, needle):
    result = runner.invoke(app, args + (["--out", str(tmp_path / "o")]
                                        if args[0] != "evaluate" else []))
    assert result.exit_code == 2, result.output
    assert needle in result.output


def test_corrupt_policy_and_unwritable_results(tmp_path):
    bad = tmp_path / "policy.pt"
    bad.write_bytes(b"garbage")
    r = runner.invoke(app, ["evaluate", "--policy", str(bad), "--method", "DQN"])
    assert r.exit_code == 2 and "policy.pt" in r.output
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = runner.invoke(app, ["train", "--method", "DQN", "--episodes", "1", "--out",
                            str(blocker / "runs"), "--config", json.dumps(FAST_ENV)])
    assert r.exit_code == 2 and "cannot write" in r.output


@pytest.mark.parametrize("executor", ["process", "ray"])
@pytest.mark.parametrize("inside", [False, True])
def test_reproduce_refuses_an_out_that_is_a_file_before_any_run_starts(tmp_path, executor,
                                                                        inside):
    """--out a file (or a folder under a file): refused before the runs are counted, so no job
    process and no Ray is started."""
    from tests.cli.refusal import refused

    blocker = tmp_path / "file"
    blocker.write_text("x")
    out = blocker / "results" if inside else blocker
    refused(["reproduce", "--quick", "--methods", "DQN", "--no-sb3", "--no-highway-check",
             "--executor", executor, "--out", str(out)], f"--out {out}", "is a file",
            absent="to run now")
    assert blocker.read_text() == "x"


def test_job_groups_by_hand(monkeypatch):
    """Seed-major todo; groups of 2 for our methods, the SB3 check one seed per job."""
    from socialdrive.studies.learners.reproduce import job_groups

    todo = [("DQN", 0), ("SB3 DQN", 0), ("DQN", 1), ("DQN-YI", 1), ("DQN", 2), ("SB3 DQN", 1)]
    assert job_groups(todo, 2) == [("DQN", [0, 1]), ("SB3 DQN", [0]), ("DQN-YI", [1]),
                                   ("DQN", [2]), ("SB3 DQN", [1])]
    assert job_groups(todo, 1) == [(m, [k]) for m, k in todo]


def test_a_grouped_reproduce_writes_the_runs_a_plain_one_writes(tmp_path, monkeypatch):
    """--group 2: each seed's episodes, policy and evaluation as one seed per job (train_group
    writes each seed's run as alone); the tables the same."""
    import torch

    from socialdrive.agents.persistence import load_payload
    s = ReproduceSettings(out=tmp_path / "plain", methods=("DQN",), seeds=3, train_episodes=3,
                          eval_episodes=4, eval_num_envs=2, jobs=1, checkpoint_every=2,
                          env_config=FAST_ENV, sb3=False, cases=False, highway_check=False,
                          group=1, update="torch")  # (JAX's groups: tests/runs/test_train_jax.py)
    reproduce(s, log=lambda *_: None)
    from socialdrive.runs import job as job_module

    groups, real = [], job_module.train_group
    monkeypatch.setattr(job_module, "train_group",
                        lambda g, *a, **k: groups.append([x.seed for x in g]) or real(g, *a, **k))
    lines: list[str] = []
    reproduce(dataclasses.replace(s, out=tmp_path / "grouped", group=2), log=lines.append)
    assert groups == [[0, 1]]  # seed 2, alone in its group, is a plain job
    assert sum("DQN seed" in ln for ln in lines) == 3
    for k in range(3):
        a, b = (tmp_path / d / "runs" / "dqn" / f"seed{k}" for d in ("plain", "grouped"))
        pa, pb = (load_payload(d / "policy.pt")["policy"]["q"] for d in (a, b))
        assert all(torch.equal(pa[n], pb[n]) for n in pa)
        ea, eb = (json.loads((d / "eval_batch.json").read_text()) for d in (a, b))
        assert ea["summary"] == eb["summary"]
        drop = lambda d: {k: v for k, v in d.items() if k != "policy_sha256"}  # noqa: E731
        assert drop(ea["settings"]) == drop(eb["settings"])  # (the file's bytes differ: its
        # zip records are named after the atomic write's temporary file)
    assert ((tmp_path / "plain" / "table2.csv").read_bytes()
            == (tmp_path / "grouped" / "table2.csv").read_bytes())
    assert "group" in json.loads((tmp_path / "grouped" / "protocol.json").read_text())["settings"]
    assert "group" not in json.loads((tmp_path / "plain" / "protocol.json").read_text())["settings"]


def test_the_highway_check_is_sized_by_power_in_a_new_folder_and_as_before_in_an_old_one(
        tmp_path):
    """A new folder: each check's episodes see a 2-point difference in success or collisions
    (1571 at 95 % / 5 % over 5000 batch episodes, worked by hand in tests/test_intervals.py),
    at least 500 and at most the batch evaluation's; a folder whose protocol.json predates the
    setting keeps the batch evaluation's count."""
    from socialdrive.studies.learners.reproduce import check_episodes

    new = ReproduceSettings(out=tmp_path / "new")
    assert new.highway_sizing == "power" and new.eval_episodes == 5000
    rates = lambda s, c: {"success_rate": s, "collision_rate": c}  # noqa: E731
    assert check_episodes(new, rates(0.95, 0.05)) == 1571
    assert check_episodes(new, rates(0.95, 0.01)) == 1571  # the larger of the two
    assert check_episodes(new, rates(0.999, 0.001)) == 500  # (405 needed)
    assert check_episodes(new, rates(0.85, 0.15)) == 5000  # (5542 needed)
    old = tmp_path / "old"
    old.mkdir()
    (old / "protocol.json").write_text(json.dumps({"settings": {"eval_episodes": 5000}}))
    before = ReproduceSettings(out=old)
    assert before.highway_sizing == "full" and before.update == "torch" and before.group == 1
    assert check_episodes(before, rates(0.95, 0.05)) == 5000
    assert "highway_sizing" in new.to_dict() and "highway_sizing" not in before.to_dict()
    (old / "protocol.json").write_text(json.dumps({"settings": {"highway_sizing": "half"}}))
    with pytest.raises(ValueError, match="settings.highway_sizing is 'half'"):
        ReproduceSettings(out=old)


def test_the_reward_curves_hold_the_sb3_check_from_its_recorded_returns(tmp_path, monkeypatch):
    """reward_curves.png draws every method and the checks: SB3's DQN from the returns its
    run.json records (it writes no episode log), ours from episodes.csv."""
    from socialdrive.runs.folder import RunFiles
    from socialdrive.studies.learners import reproduce as reproduce_mod

    runs = tmp_path / "runs"
    ours = RunFiles(runs, "DQN", 0)
    ours.dir.mkdir(parents=True)
    rows = [{"episode": k, "env_steps": k, "return": 1.5 * k, "length": 1, "crashed": 0,
             "success": 1, "avg_speed": 20.0, "tv_intention": "passing", "wall_s": 0.0}
            for k in range(3)]
    ours.write_episodes(rows)
    sb3 = RunFiles(runs, "SB3 DQN", 0)
    sb3.dir.mkdir(parents=True)
    sb3.write_manifest({"method": "SB3 DQN", "returns": [2.0, 4.0, 8.0]})
    seen = {}
    monkeypatch.setattr(reproduce_mod, "reward_curves_png",
                        lambda curves, window: seen.update(curves) or b"png")
    s = ReproduceSettings(out=tmp_path, methods=("DQN",), seeds=1, sb3=True, update="torch")
    assert reproduce_mod.reward_curves(s, runs, {"DQN": 1, "SB3 DQN": 1}) == b"png"
    assert [list(a) for a in seen["DQN"]] == [[0.0, 1.5, 3.0]]
    assert [list(a) for a in seen["SB3 DQN"]] == [[2.0, 4.0, 8.0]]
