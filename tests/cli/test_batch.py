"""CLI contract of `simulate --backend batch`, `bench env` and `bench parity` (small sizes)."""

from __future__ import annotations

from typer.testing import CliRunner

from socialdrive.cli import app

runner = CliRunner()


def test_simulate_batch_rates():
    res = runner.invoke(app, ["simulate", "--policy", "merge", "--episodes", "50", "--backend", "batch"])
    assert res.exit_code == 0, res.output
    assert "backend=batch" in res.output and "yielding" in res.output


def test_simulate_batch_refuses_video():
    res = runner.invoke(app, ["simulate", "--backend", "batch", "--out", "x.gif"])
    assert res.exit_code == 2
    assert "highway" in res.output


def test_bench_env_last_line_is_speedup():
    res = runner.invoke(app, ["bench", "env", "--num-envs", "4", "--batch-steps", "3",
                              "--highway-steps", "2"])
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert lines[-1].startswith("speedup=") and float(lines[-1].split("=")[1]) > 0
    assert any(line.startswith("batch_bytes_per_env=") for line in lines)


def test_bench_env_on_a_stream():
    res = runner.invoke(app, ["bench", "env", "--num-envs", "3", "--batch-steps", "3",
                              "--highway-steps", "2", "--config", '{"tv_count": 4}'])
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert 'config={"tv_count": 4}' in lines and lines[-1].startswith("speedup=")
    res = runner.invoke(app, ["bench", "env", "--config", '{"tv_count": 12}'])
    assert res.exit_code == 2 and "tv_count" in res.output


def test_bench_env_rejects_unknown_backend():
    res = runner.invoke(app, ["bench", "env", "--backends", "batch,gpu"])
    assert res.exit_code == 2
    assert "gpu" in res.output


def test_bench_parity_writes_results(tmp_path):
    out = tmp_path / "parity.md"
    res = runner.invoke(app, ["bench", "parity", "--episodes", "10", "--policies", "keep",
                              "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert "revision:" in text and "| keep | collision |" in text


def test_simulate_batch_writes_labelled_interactions(tmp_path):
    from socialdrive.intent.frames_table import read_frames

    out = tmp_path / "frames.csv"
    res = runner.invoke(app, ["simulate", "--policy", "merge", "--episodes", "40", "--backend",
                              "batch", "--frames", str(out)])
    assert res.exit_code == 0, res.output
    table = read_frames(out)
    assert table["case_id"].nunique() > 20 and set(table["label"]) == {0, 1}
    assert (table.groupby("case_id")["lc_frame"].nunique() == 1).all()
