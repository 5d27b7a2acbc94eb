"""Training I/O: errors instead of tracebacks, nothing half-written, a policy file that
does not load is not kept, TensorBoard steps once each, progress without a terminal."""

import json

import pytest
import torch
from typer.testing import CliRunner

from socialdrive.agents.persistence import load_payload
from socialdrive.cli import app
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.train import TrainSettings, train
from tests.envs import FAST_ENV

runner = CliRunner()
TINY = {"episodes": 6, "checkpoint_every": 2, "env_config": FAST_ENV, "tensorboard": False}
CFG = json.dumps(FAST_ENV)


def _train_cli(out, *extra):
    return runner.invoke(app, ["train", "--method", "DQN", "--episodes", "6", "--num-envs", "2",
                               "--checkpoint-every", "2", "--out", str(out), "--config", CFG,
                               *extra])


@pytest.mark.parametrize("hp,needle", [
    ('{"learning_rate": "fast"}', "learning_rate='fast': must be a finite number > 0"),
    ('{"hidden": 5}', "hidden=5: must be a non-empty list of positive integers"),
])
def test_hp_of_a_wrong_type_exits_2_naming_the_key_and_value(tmp_path, hp, needle):
    r = _train_cli(tmp_path, "--hp", hp)
    assert r.exit_code == 2, r.output
    assert r.stderr.startswith("error: --hp: ") and needle in r.stderr


@pytest.mark.parametrize("content", ["[1, 2]", '"done"', '{"status": 3}', '{"settings": []}'])
def test_a_run_json_that_is_not_a_json_object_exits_2_naming_it(tmp_path, content):
    files = RunFiles(tmp_path, "DQN", 0)
    files.dir.mkdir(parents=True)
    files.manifest.write_text(content)
    r = _train_cli(tmp_path, "--resume")
    assert r.exit_code == 2, r.output
    assert f"error: {files.manifest}: " in r.stderr and "want a JSON" in r.stderr
    assert files.manifest.read_text() == content


def _torch_save_fails_on_call(monkeypatch, n):
    """torch.save as on a full disk from its n-th call on: part of the file, then the
    RuntimeError torch's zip writer raises ("unexpected pos"), as measured on a 300 kB tmpfs."""
    real, calls = torch.save, []

    def save(obj, f, *args, **kwargs):
        calls.append(str(f))
        if len(calls) < n:
            return real(obj, f, *args, **kwargs)
        with open(f, "wb") as fh:
            fh.write(b"PK\x03\x04 partial")
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 285952 "
                           "vs 285860")

    monkeypatch.setattr(torch, "save", save)
    return calls


def test_a_full_disk_exits_2_naming_the_checkpoint_and_keeps_the_previous_one(tmp_path,
                                                                            monkeypatch):
    calls = _torch_save_fails_on_call(monkeypatch, 2)  # the first checkpoint is written
    r = _train_cli(tmp_path)
    files = RunFiles(tmp_path, "DQN", 0)
    assert r.exit_code == 2, r.output
    assert f"error: cannot write {files.checkpoint}: torch.save failed" in r.stderr
    assert "unexpected pos" in r.stderr and "the disk may be full" in r.stderr
    assert len(calls) == 2
    monkeypatch.undo()
    assert load_payload(files.checkpoint)["extra"]["episodes"] >= 2  # the first, intact
    assert not files.policy.exists()
    assert sorted(p.name for p in files.dir.iterdir() if p.name.startswith(".")) == []


def test_a_full_disk_when_writing_the_policy_leaves_no_policy_file(tmp_path, monkeypatch):
    files = RunFiles(tmp_path, "DQN", 0)
    s = TrainSettings("DQN", num_envs=2, **{**TINY, "checkpoint_every": 100})
    _torch_save_fails_on_call(monkeypatch, 1)  # policy.pt is the first torch file of this run
    with pytest.raises(ValueError, match="cannot write .*policy.pt: torch.save failed"):
        train(s, tmp_path, progress=False)
    assert not files.policy.exists() and not files.checkpoint.exists()
    assert sorted(p.name for p in files.dir.iterdir() if p.name.startswith(".")) == []


def test_resume_of_a_finished_run_with_a_truncated_policy_trains_it_again(tmp_path):
    s = TrainSettings("DQN", num_envs=2, **TINY)
    files = train(s, tmp_path, progress=False).files
    good = load_payload(files.policy)["policy"]["q"]
    size = files.policy.stat().st_size
    with files.policy.open("r+b") as f:  # a copy cut short
        f.truncate(size // 2)
    r = _train_cli(tmp_path, "--resume")
    assert r.exit_code == 0, r.output
    assert "policy.pt is unreadable" in r.output and "training it again" in r.output
    again = load_payload(files.policy)["policy"]["q"]  # a non-atomic write would keep the truncated file
    assert again.keys() == good.keys()  # same machine, same seed: the same policy
    assert all(torch.equal(again[k], good[k]) for k in good)
    assert (files.dir / "policy.unreadable.pt").stat().st_size == size // 2
    r = _train_cli(tmp_path, "--resume")  # now nothing to do, and it says so
    assert r.exit_code == 0 and "already trained" in r.output
    assert "wrote" not in r.output


def _tb_steps(tb_dir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tb_dir))
    acc.Reload()
    return [e.step for e in acc.Scalars("episode/return")]


def test_a_restart_before_the_first_checkpoint_logs_each_tensorboard_step_once(tmp_path):
    s = TrainSettings("DQN", num_envs=2, **{**TINY, "checkpoint_every": 100,
                                            "tensorboard": True})
    files = train(s, tmp_path, progress=False).files
    assert _tb_steps(files.tensorboard) == list(range(6))
    # as if the first session had been killed before its first checkpoint: TensorBoard events
    # and run.json ("running") on disk, no checkpoint and no policy
    files.checkpoint.unlink()
    files.policy.unlink()
    files.write_manifest({**files.read_manifest(), "status": "running"})
    train(s, tmp_path, resume=True, progress=False)
    assert _tb_steps(files.tensorboard) == list(range(6))  # not 0..5 twice


def test_progress_without_a_terminal_is_plain_lines(tmp_path):
    r = runner.invoke(app, ["train", "--method", "DQN", "--episodes", "40", "--num-envs", "4",
                            "--checkpoint-every", "20", "--out", str(tmp_path), "--config", CFG])
    assert r.exit_code == 0, r.output
    assert "\r" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("DQN seed 0: ")]
    assert [ln.split()[3] for ln in lines] == [f"{k}/40" for k in range(2, 41, 2)], r.stderr
    assert all(", collisions " in ln and ", ret " in ln for ln in lines)


def test_resume_with_another_method_is_refused_naming_the_run_on_disk(tmp_path):
    assert _train_cli(tmp_path).exit_code == 0  # a DQN run
    r = runner.invoke(app, ["train", "--method", "A2C", "--episodes", "6", "--num-envs", "2",
                            "--checkpoint-every", "2", "--out", str(tmp_path), "--config", CFG,
                            "--resume"])
    assert r.exit_code == 2, r.output
    assert "--resume: " in r.stderr and "no run of A2C seed 0" in r.stderr
    assert "runs of seed 0 of: DQN" in r.stderr
    assert not (tmp_path / "a2c").exists()


def test_evaluate_refuses_an_out_that_is_a_directory_before_any_work(tmp_path):
    files = train(TrainSettings("DQN", num_envs=2, **TINY), tmp_path, progress=False).files
    out = tmp_path / "summary"
    out.mkdir()
    r = runner.invoke(app, ["evaluate", "--policy", str(files.policy), "--method", "DQN",
                            "--episodes", "4", "--num-envs", "2", "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert f"error: --out {out} is a directory" in r.stderr
    assert "collision_rate" not in r.output  # refused before evaluating


@pytest.mark.parametrize("method", ["A2C", "D3QN", "DQN-YI"])
def test_evaluate_with_another_method_than_the_policys_exits_2(tmp_path, method):
    files = train(TrainSettings("DQN", num_envs=2, **TINY), tmp_path, progress=False).files
    r = runner.invoke(app, ["evaluate", "--policy", str(files.policy), "--method", method,
                            "--episodes", "4", "--num-envs", "2"])
    assert r.exit_code == 2, r.output
    assert f"error: {files.policy}: a policy of DQN, not of --method {method}" in r.stderr
    assert "collision_rate" not in r.output
