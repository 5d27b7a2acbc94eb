"""`socialdrive table`: Table II and the ablations from the committed run folders alone."""

import shutil
from pathlib import Path

from typer.testing import CliRunner

from socialdrive.cli import app

RESULTS = Path(__file__).resolve().parents[2] / "results"
HEADER_LINES = 5  # title, blank, command, revision, how the table was made
runner = CliRunner()


def test_table_from_the_committed_runs_equals_the_committed_tables(tmp_path):
    r = runner.invoke(app, ["table", "--runs", str(RESULTS), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    for name in ("table2.csv", "ablations.csv"):
        assert (tmp_path / name).read_bytes() == (RESULTS / name).read_bytes(), name
    for name in ("table2.md", "ablations.md"):
        ours = (tmp_path / name).read_text().splitlines()
        committed = (RESULTS / name).read_text().splitlines()
        assert ours[:2] != [] and ours[1] == committed[1] == ""
        assert ours[HEADER_LINES:] == committed[HEADER_LINES:], name
        assert "no training, no evaluation" in ours[4]


def _copy_run(tmp_path, method_dir: str) -> Path:
    run = tmp_path / "res" / "runs" / method_dir / "seed0"
    shutil.copytree(RESULTS / "runs" / method_dir / "seed0", run)
    return run


def test_table_refuses_a_run_without_an_evaluation_naming_it(tmp_path):
    run = _copy_run(tmp_path, "dqn")
    (run / "eval_batch.json").unlink()
    r = runner.invoke(app, ["table", "--runs", str(tmp_path / "res"), "--out", str(tmp_path)])
    assert r.exit_code == 2
    assert "no evaluation" in r.output and "seed0" in r.output


def test_table_refuses_an_evaluation_of_another_policy_file(tmp_path):
    run = _copy_run(tmp_path, "dqn")
    with (run / "policy.pt").open("ab") as f:
        f.write(b"\0")  # the file is another one now: its evaluation is stale
    r = runner.invoke(app, ["table", "--runs", str(tmp_path / "res"), "--out", str(tmp_path)])
    assert r.exit_code == 2
    assert "another policy file" in r.output and "eval_batch.json" in r.output
    assert not (tmp_path / "table2.csv").exists()


def test_evaluate_writes_into_the_run_folder_and_table_reads_it(tmp_path):
    import json

    from socialdrive.runs.folder import RunFiles, file_sha256
    from socialdrive.runs.train import TrainSettings, train
    from tests.envs import FAST_ENV

    files = train(TrainSettings("DQN", num_envs=2, episodes=4, checkpoint_every=2,
                                env_config=FAST_ENV, tensorboard=False),
                  tmp_path / "res" / "runs", progress=False).files
    args = ["--method", "DQN", "--episodes", "4", "--num-envs", "2"]
    r = runner.invoke(app, ["evaluate", "--run", str(files.dir)] + args
                      + ["--out", str(tmp_path / "extra.json")])
    assert r.exit_code == 0, r.output
    written = json.loads(files.eval_file("batch").read_text())
    assert written["settings"]["policy_sha256"] == file_sha256(files.policy)
    # in the world the run was trained in, under the key reproduce's evaluation has
    from socialdrive.runs.evaluate import EvalSettings
    from socialdrive.runs.run import eval_key

    assert written["settings"]["env_config"] == FAST_ENV
    assert written["settings"] == eval_key(EvalSettings(4, 2, "batch", env_config=FAST_ENV),
                                           None, file_sha256(files.policy))
    r = runner.invoke(app, ["evaluate", "--run", str(files.dir), "--config", '{"duration": 9}']
                      + args)
    assert r.exit_code == 2 and "the world it was trained" in r.output
    assert json.loads((tmp_path / "extra.json").read_text()) == written["summary"]
    stamp = files.eval_file("batch").stat().st_mtime_ns
    r = runner.invoke(app, ["evaluate", "--policy", str(files.policy)] + args)  # cached
    assert r.exit_code == 0, r.output
    assert files.eval_file("batch").stat().st_mtime_ns == stamp
    r = runner.invoke(app, ["evaluate", "--policy", str(files.checkpoint)] + args)
    assert r.exit_code == 0 and "nothing written into a run folder" in r.output
    assert files.eval_file("batch").stat().st_mtime_ns == stamp
    r = runner.invoke(app, ["table", "--runs", str(tmp_path / "res"), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "table2.csv").read_text().splitlines()[1].startswith("DQN,0,4,")
    assert RunFiles(tmp_path / "res" / "runs", "DQN", 0).dir == files.dir
