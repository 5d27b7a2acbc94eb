"""`Run` (a run folder read through its format) and the trainers' `is_done`, on folders faked
on disk: no training, no evaluation."""

import json

import pytest

from socialdrive.runs.evaluate import EvalSettings
from socialdrive.runs.folder import RunFiles, file_sha256
from socialdrive.runs.job import LoopTrainer
from socialdrive.runs.run import Run, eval_key, find_runs
from socialdrive.runs.sb3_check import METHOD as SB3_METHOD
from socialdrive.runs.trainer import RunSpec
from socialdrive.runs.trainers import check_methods, is_check, open_run, trainer_of

SPEC = RunSpec("DQN", 2, episodes=10, num_envs=2, checkpoint_every=5)
EV = EvalSettings(episodes=4, num_envs=2)


def _fake_run(runs_dir, spec=SPEC, status="done", episodes=None, policy=b"weights",
              evaluated=True, **settings_changes):
    """A run folder as `train` and `evaluate_run` leave it, written by hand."""
    files = RunFiles(runs_dir, spec.method, spec.seed)
    files.dir.mkdir(parents=True)
    settings = {**LoopTrainer(spec.method).train_settings(spec).to_dict(), **settings_changes}
    files.write_manifest({"method": spec.method, "settings": settings, "status": status,
                          "episodes": spec.episodes if episodes is None else episodes,
                          "wall_s": 12.5, "env_s": 3.0, "agent_s": 9.0, "transitions": 80,
                          "updates": 70})
    files.policy.write_bytes(policy)
    if evaluated:
        key = eval_key(EV, spec.model, file_sha256(files.policy))
        files.eval_file(EV.backend).write_text(json.dumps(
            {"method": spec.method, "settings": key, "summary": {"collision_rate": 0.25}}))
    return files


def test_a_run_trained_and_evaluated_as_asked_is_done(tmp_path):
    _fake_run(tmp_path)
    run = open_run(tmp_path, "DQN", 2)
    assert run.status == "done" and run.episodes_done == 10 and run.train_episodes == 10
    assert run.training_wall_s == 12.5
    assert run.timing == {"wall_s": 12.5, "env_s": 3.0, "agent_s": 9.0, "transitions": 80,
                          "updates": 70}
    assert trainer_of("DQN").is_done(run, SPEC, EV)
    assert run.evaluation(EV)["summary"] == {"collision_rate": 0.25}
    assert run.current_evaluation("batch")["summary"] == {"collision_rate": 0.25}


@pytest.mark.parametrize("fake", [
    {"status": "stopped"},  # stopped by Ctrl-C or --max-runs
    {"status": "running"},  # killed
    {"episodes": 6},  # a shorter run than asked for
    {"num_envs": 4},  # another experiment (a setting a resume may not change)
    {"evaluated": False},  # trained, not evaluated
])
def test_a_run_not_trained_or_not_evaluated_as_asked_is_not_done(tmp_path, fake):
    _fake_run(tmp_path, **fake)
    assert not trainer_of("DQN").is_done(open_run(tmp_path, "DQN", 2), SPEC, EV)


def test_no_run_folder_is_not_done(tmp_path):
    run = open_run(tmp_path, "DQN", 2)
    assert run.status is None and run.episodes_done == 0
    assert not trainer_of("DQN").is_done(run, SPEC, EV)


def test_the_settings_a_resume_may_change_do_not_make_another_run(tmp_path):
    _fake_run(tmp_path, checkpoint_every=50, tensorboard=False)
    assert trainer_of("DQN").is_done(open_run(tmp_path, "DQN", 2), SPEC, EV)
    longer = RunSpec("DQN", 2, episodes=20, num_envs=2, checkpoint_every=5)
    assert not trainer_of("DQN").is_done(open_run(tmp_path, "DQN", 2), longer, EV)


def test_an_evaluation_of_another_policy_file_or_other_settings_is_stale(tmp_path):
    files = _fake_run(tmp_path)
    run = open_run(tmp_path, "DQN", 2)
    assert run.evaluation(EvalSettings(episodes=5, num_envs=2)) is None  # other settings
    assert run.evaluation(EV, model="other.json") is None  # another intention model
    files.policy.write_bytes(b"retrained")
    assert run.evaluation(EV) is None
    assert not trainer_of("DQN").is_done(run, SPEC, EV)
    with pytest.raises(ValueError, match="another policy file"):
        run.current_evaluation("batch")
    files.policy.unlink()
    with pytest.raises(ValueError, match="no policy file"):
        run.current_evaluation("batch")
    assert run.current_evaluation("highway") is None  # none on that backend


def test_the_sb3_check_is_a_trainer_whose_policy_is_its_model(tmp_path):
    assert check_methods() == (SB3_METHOD,) and is_check(SB3_METHOD) and not is_check("DQN")
    sb3 = trainer_of(SB3_METHOD)
    assert sb3.obs_method == "DQN" and trainer_of("DQN-YI").obs_method == "DQN-YI"
    files = RunFiles(tmp_path, SB3_METHOD, 0)
    files.dir.mkdir(parents=True)
    files.manifest.write_text(json.dumps({"method": SB3_METHOD, "seed": 0, "episodes": 10,
                                          "backend": "batch", "num_envs": 8, "wall_s": 3.0}))
    run = sb3.run(tmp_path, 0)
    assert run.policy == files.sb3_model
    spec = RunSpec(SB3_METHOD, 0, episodes=10)
    assert not sb3.is_done(run, spec, EV)  # no model.zip
    files.sb3_model.write_bytes(b"zip")
    assert not sb3.is_done(run, spec, EV)  # not evaluated
    key = eval_key(EV, None, file_sha256(files.sb3_model))
    files.eval_file("batch").write_text(json.dumps({"settings": key, "summary": {}}))
    assert sb3.is_done(run, spec, EV)
    assert "on the same 8 envs of the batch backend" in sb3.table_note(run)
    assert trainer_of("DQN").table_note(open_run(tmp_path, "DQN", 0)) is None


def test_an_unknown_method_has_no_trainer():
    with pytest.raises(ValueError, match="unknown method 'DQN-XL'"):
        trainer_of("DQN-XL")


def test_find_runs_reads_each_method_from_its_manifest(tmp_path):
    _fake_run(tmp_path)
    _fake_run(tmp_path, RunSpec("Double DQN", 0, episodes=10))
    assert find_runs(tmp_path) == {"DQN": [2], "Double DQN": [0]}
    bad = RunFiles(tmp_path, "DQN-YI", 1)
    bad.dir.mkdir(parents=True)
    bad.manifest.write_text(json.dumps({"method": "DQN"}))
    with pytest.raises(ValueError, match="does not name its folder"):
        find_runs(tmp_path)


def test_a_folder_given_by_path_reads_the_same(tmp_path):
    files = _fake_run(tmp_path)
    run = Run(RunFiles.at(files.dir), "DQN")
    assert run.seed is None and run.policy == files.policy
    assert run.evaluation(EV) == open_run(tmp_path, "DQN", 2).evaluation(EV)
