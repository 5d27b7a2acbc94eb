import json

import pytest

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.experiments.run_files import RunFiles
from socialdrive.experiments.runs import EvalSettings, ensure_policy, eval_path, run_job
from socialdrive.experiments.train import TrainSettings
from tests.experiments.conftest import FAST_ENV

# early learning, so that the policy has had gradient updates and a retrain could differ
HP = TABLE_I.replace(learning_starts=10, batch_size=8)


def _settings(method: str) -> tuple[TrainSettings, EvalSettings]:
    ts = TrainSettings(method, seed=3, episodes=12, num_envs=2, checkpoint_every=4,
                       env_config=FAST_ENV, tensorboard=False, hp=HP)
    return ts, EvalSettings(episodes=10, num_envs=5, env_config=FAST_ENV)


@pytest.mark.parametrize("method", ["DQN", "A2C"])
def test_a_lost_policy_keeps_its_evaluation_and_retrains_identically(tmp_path, method):
    ts, ev = _settings(method)
    first = run_job(ts, str(tmp_path), ev)
    files = RunFiles(tmp_path, method, 3)
    assert files.read_manifest()["updates"] > 0
    files.policy.unlink()
    files.checkpoint.unlink()
    again = run_job(ts, str(tmp_path), ev)  # the table needs only the evaluation
    assert again["eval"] == first["eval"] and not files.policy.exists()
    check = ensure_policy(ts, str(tmp_path), ev)
    assert files.policy.is_file()
    assert check is not None and check["identical"], check
    assert check["before"] == check["after"]
    old = eval_path(files, "batch").with_name("eval_batch.before-retrain.json")
    assert json.loads(old.read_text())["summary"] == first["eval"]["summary"]
    assert ensure_policy(ts, str(tmp_path), ev) is None  # nothing to do now


def test_a_retrained_policy_that_differs_is_reported(tmp_path):
    ts, ev = _settings("DQN")
    run_job(ts, str(tmp_path), ev)
    files = RunFiles(tmp_path, "DQN", 3)
    path = eval_path(files, "batch")
    data = json.loads(path.read_text())
    data["summary"]["success_rate"] = 0.123456  # as if the first training had gone otherwise
    path.write_text(json.dumps(data))
    files.policy.unlink()
    check = ensure_policy(ts, str(tmp_path), ev)
    assert check is not None and not check["identical"]
    assert check["before"]["success_rate"] == 0.123456
