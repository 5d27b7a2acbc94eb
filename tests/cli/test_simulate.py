"""`simulate` and `cases` refuse bad input with one `error:` line and exit code 2,
before any work and without writing anything (no traceback)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from socialdrive.cli import app

runner = CliRunner()


def _refused(args: list[str], *words: str) -> str:
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert "Traceback" not in res.output and "error: " in res.output, res.output
    for w in words:
        assert w in res.output, res.output
    return res.output


def test_out_that_is_a_directory(tmp_path):
    folder = tmp_path / "videos"
    folder.mkdir()
    _refused(["simulate", "--preset", "paper-case-1", "--out", str(folder)],
             "--out", str(folder), "is a directory")
    assert list(tmp_path.iterdir()) == [folder] and list(folder.iterdir()) == []


def test_out_named_gif_that_is_a_directory(tmp_path):
    folder = tmp_path / "run.gif"
    folder.mkdir()
    _refused(["simulate", "--preset", "paper-case-1", "--out", str(folder)],
             "--out", "is a directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif"]


def test_default_csv_beside_the_video_that_is_a_directory(tmp_path):
    (tmp_path / "run.csv").mkdir()
    _refused(["simulate", "--preset", "paper-case-1", "--out", str(tmp_path / "run.gif")],
             "--csv", "run.csv", "is a directory")
    assert not (tmp_path / "run.gif").exists()


def test_two_outputs_on_one_path(tmp_path):
    gif = tmp_path / "run.gif"
    _refused(["simulate", "--preset", "paper-case-1", "--out", str(gif), "--csv", str(gif)],
             "--out", "--csv", "same file")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("seed", ["-1", "-100"])
@pytest.mark.parametrize("extra", [[], ["--episodes", "3", "--backend", "batch"]])
def test_negative_seed(seed, extra):
    _refused(["simulate", "--preset", "paper-case-1", "--seed", seed, *extra],
             f"--seed {seed}", ">= 0")


@pytest.mark.parametrize(("config", "words"), [
    ({"preset": ["paper-case-1"]}, ["'preset'", "['paper-case-1']", "paper-case-2"]),
    ({"preset": {"a": 1}}, ["'preset'", "{'a': 1}"]),
    ({"screen_width": 0}, ["'screen_width'", "0", "[16, 4096]"]),
    ({"screen_height": "tall"}, ["'screen_height'", "'tall'", "[16, 4096]"]),
    ({"screen_width": 800.5}, ["'screen_width'", "800.5", "integers"]),
    ({"centering_position": [0.4]}, ["'centering_position'", "[0.4]", "[0, 1]"]),
])
def test_bad_config_before_any_work(tmp_path, config, words):
    out = tmp_path / "run.gif"
    _refused(["simulate", "--out", str(out), "--config", json.dumps(config)], "--config", *words)
    assert list(tmp_path.iterdir()) == []


def test_config_that_is_not_json():
    _refused(["simulate", "--config", "{tv_speed: 40}"], "--config", "{tv_speed: 40}", "JSON")


def test_train_config_is_checked_up_front(tmp_path):
    """`train` shares the --config parser: a bad key fails before any training."""
    out = tmp_path / "run"
    _refused(["train", "--method", "DQN", "--episodes", "1", "--out", str(out),
              "--config", json.dumps({"preset": ["paper-case-1"]})], "--config", "'preset'")
    assert not out.exists()


@pytest.mark.parametrize("name", ["run.avi", "run", "run.gif.txt"])
def test_video_suffix_before_any_work(tmp_path, name):
    _refused(["simulate", "--preset", "paper-case-1", "--out", str(tmp_path / name)],
             "--out", name, ".gif", ".mp4")
    assert list(tmp_path.iterdir()) == []


def test_cases_refuses_an_out_that_is_a_file(tmp_path):
    f = tmp_path / "results"
    f.write_text("x")
    _refused(["cases", "--policy", str(tmp_path / "policy.pt"), "--out", str(f)],
             "--out", "is a file")


def test_cases_refuses_a_gif_path_that_is_a_directory(tmp_path):
    (tmp_path / "case2.gif").mkdir()
    _refused(["cases", "--policy", str(tmp_path / "policy.pt"), "--out", str(tmp_path)],
             "case2.gif", "is a directory")


def test_cases_names_a_missing_policy(tmp_path):
    _refused(["cases", "--policy", str(tmp_path / "policy.pt"), "--out", str(tmp_path / "o")],
             "policy.pt")
    assert not (tmp_path / "o").exists()


def test_demo_refuses_an_output_that_is_a_directory_before_any_work(tmp_path):
    (tmp_path / "outcome_rates.txt").mkdir()
    _refused(["demo", "--out", str(tmp_path), "--episodes", "2"],
             "outcome_rates.txt", "is a directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["outcome_rates.txt"]
