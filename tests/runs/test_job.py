import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.runs.folder import RunFiles, file_sha256
from socialdrive.runs.job import EvalSettings, evaluate_run, run_job
from socialdrive.runs.run import Run
from socialdrive.runs.train import TrainSettings
from socialdrive.studies.learners.table import retrain_summary
from tests.envs import FAST_ENV

# early learning, so that the policy has had gradient updates and a retrain could differ
HP = TABLE_I.replace(learning_starts=10, batch_size=8)


def _settings(method: str) -> tuple[TrainSettings, EvalSettings]:
    ts = TrainSettings(method, seed=3, episodes=12, num_envs=2, checkpoint_every=4,
                       env_config=FAST_ENV, tensorboard=False, hp=HP)
    return ts, EvalSettings(episodes=10, num_envs=5, env_config=FAST_ENV)


@pytest.mark.parametrize("method", ["DQN", "A2C"])
def test_a_lost_policy_is_retrained_and_on_one_machine_comes_out_identical(tmp_path, method):
    ts, ev = _settings(method)
    first = run_job(ts, str(tmp_path), ev)
    assert first["retrain"] is None
    files = RunFiles(tmp_path, method, 3)
    assert files.read_manifest()["updates"] > 0
    files.policy.unlink()
    files.checkpoint.unlink()
    again = run_job(ts, str(tmp_path), ev)
    assert files.policy.is_file()
    check = again["retrain"]
    assert check is not None and check["identical"], check
    assert again["eval"]["summary"] == first["eval"]["summary"]
    old = files.before_retrain_file("batch")
    assert json.loads(old.read_text())["summary"] == first["eval"]["summary"]


def test_a_retrained_policy_that_differs_is_reported_and_its_new_evaluation_is_used(tmp_path):
    ts, ev = _settings("DQN")
    first = run_job(ts, str(tmp_path), ev)
    files = RunFiles(tmp_path, "DQN", 3)
    path = files.eval_file("batch")
    data = json.loads(path.read_text())
    data["summary"]["collision_rate"] = 0.123456  # as if the first training had gone otherwise
    data["settings"]["policy_sha256"] = "0" * 64  # (then its policy file was another)
    path.write_text(json.dumps(data))
    files.policy.unlink()
    again = run_job(ts, str(tmp_path), ev)
    check = again["retrain"]
    assert check is not None and not check["identical"]
    assert check["before"]["collision_rate"] == 0.123456
    assert again["eval"]["summary"] == first["eval"]["summary"]  # the new policy's evaluation
    note = retrain_summary([check])
    assert "0 came out identical" in note and "DQN 3: 12.3 ->" in note


class _Constant:
    def act(self, obs, deterministic=True):
        return np.zeros(len(obs), dtype=int)


def test_file_sha256_is_the_standard_digest(tmp_path):
    (tmp_path / "f").write_bytes(b"abc")  # FIPS 180-2's example
    assert file_sha256(tmp_path / "f") == (
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad")


def test_an_evaluation_is_cached_by_the_policy_files_sha256_and_the_settings(tmp_path):
    files = RunFiles(tmp_path, "DQN", 0)
    files.dir.mkdir(parents=True)
    files.policy.write_bytes(b"one")
    ev = EvalSettings(episodes=4, num_envs=2, env_config=FAST_ENV)
    loads = []

    def load():
        loads.append(1)
        return _Constant()

    first = evaluate_run(Run(files, "DQN"), ev, load=load)
    assert first["settings"]["policy_sha256"] == hashlib.sha256(b"one").hexdigest()
    assert evaluate_run(Run(files, "DQN"), ev, load=load) == first and len(loads) == 1
    files.policy.write_bytes(b"two")  # a retrain: the evaluation of the old file is stale
    second = evaluate_run(Run(files, "DQN"), ev, load=load)
    assert len(loads) == 2 and second["settings"]["policy_sha256"] == hashlib.sha256(
        b"two").hexdigest()
    assert json.loads(files.eval_file("batch").read_text()) == second
    evaluate_run(Run(files, "DQN"), EvalSettings(episodes=3, num_envs=2, env_config=FAST_ENV),
                 load=load)  # other settings: another key
    assert len(loads) == 3


def test_every_committed_evaluation_is_stamped_with_the_policy_file_beside_it():
    runs = Path(__file__).resolve().parents[2] / "results" / "runs"
    evals = [p for p in sorted(runs.glob("*/seed*/eval_*.json"))
             if not p.name.endswith(".before-retrain.json")]
    assert len(evals) == 68
    for path in evals:
        policy = path.parent / "policy.pt"
        if not policy.is_file():
            policy = path.parent / "model.zip"
        assert json.loads(path.read_text())["settings"]["policy_sha256"] == file_sha256(policy)
