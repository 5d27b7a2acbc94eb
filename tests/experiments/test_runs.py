import json

import pytest

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.experiments.reproduce import _retrain_summary
from socialdrive.experiments.run_files import RunFiles
from socialdrive.experiments.runs import EvalSettings, eval_path, run_job
from socialdrive.experiments.train import TrainSettings
from tests.experiments.conftest import FAST_ENV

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
    old = eval_path(files, "batch").with_name("eval_batch.before-retrain.json")
    assert json.loads(old.read_text())["summary"] == first["eval"]["summary"]


def test_a_retrained_policy_that_differs_is_reported_and_its_new_evaluation_is_used(tmp_path):
    ts, ev = _settings("DQN")
    first = run_job(ts, str(tmp_path), ev)
    files = RunFiles(tmp_path, "DQN", 3)
    path = eval_path(files, "batch")
    data = json.loads(path.read_text())
    data["summary"]["collision_rate"] = 0.123456  # as if the first training had gone otherwise
    path.write_text(json.dumps(data))
    files.policy.unlink()
    again = run_job(ts, str(tmp_path), ev)
    check = again["retrain"]
    assert check is not None and not check["identical"]
    assert check["before"]["collision_rate"] == 0.123456
    assert again["eval"]["summary"] == first["eval"]["summary"]  # the new policy's evaluation
    note = _retrain_summary([check])
    assert "0 came out identical" in note and "DQN 3: 12.3 ->" in note
