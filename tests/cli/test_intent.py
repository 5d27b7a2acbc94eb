"""CLI contract of `socialdrive intent ...` and `socialdrive bench intent`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyagrum as gum
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.intent.synthetic import synthetic_frames

runner = CliRunner()
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def frames_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("frames") / "frames.csv"
    synthetic_frames(8, 31, separation=1.5, seed=4).to_csv(p, index=False)
    return p


@pytest.fixture(scope="module")
def model_json(frames_csv: Path) -> Path:
    out = frames_csv.parent / "model.json"
    res = runner.invoke(app, ["intent", "fit", "--frames", str(frames_csv), "--k", "8",
                              "--out", str(out), "--p1", "0.02", "--p2", "0.98"])
    assert res.exit_code == 0, res.output
    return out


def test_fit_writes_json_and_bifxml(model_json: Path) -> None:
    data = json.loads(model_json.read_text())
    assert data["k"] == 8 and data["p1"] == 0.02 and data["p2"] == 0.98
    bn = gum.loadBN(str(model_json.with_suffix(".bifxml")))
    assert bn.variable("RD").domainSize() == 8


def _last_float(output: str) -> float:
    return float(output.strip().splitlines()[-1])


def test_posterior_last_line_is_a_probability(model_json: Path) -> None:
    res = runner.invoke(app, ["intent", "posterior", "--model", str(model_json),
                              "--svo", "50", "--ra", "-0.5", "--rv", "2", "--rd", "8"])
    assert res.exit_code == 0, res.output
    p = _last_float(res.output)
    assert 0.0 <= p <= 1.0


def test_posterior_responds_to_evidence(model_json: Path) -> None:
    # synthetic yielding = high SVO, RA, RV, RD
    args = ["intent", "posterior", "--model", str(model_json)]
    hi = runner.invoke(app, [*args, "--svo", "70", "--ra", "2", "--rv", "6", "--rd", "25"])
    lo = runner.invoke(app, [*args, "--svo", "20", "--ra", "-2", "--rv", "-6", "--rd", "-15"])
    assert _last_float(hi.output) > 0.9 > 0.1 > _last_float(lo.output)


@pytest.mark.parametrize("args,message", [
    (["intent", "posterior", "--model", "/nonexistent/m.json", "--svo", "1", "--ra", "0",
      "--rv", "0", "--rd", "0"], "model file not found"),
    (["intent", "fit", "--frames", "/nonexistent/f.csv", "--out", "/tmp/x.json"], "not found"),
    (["intent", "evaluate", "--frames", "/nonexistent/f.csv"], "not found"),
    (["intent", "plot", "--frames", "/nonexistent/f.csv"], "not found"),
])
def test_bad_input_exits_2(args: list[str], message: str) -> None:
    res = runner.invoke(app, args)
    assert res.exit_code == 2
    assert message in res.output


def test_fit_bad_k_exits_2(frames_csv: Path, tmp_path: Path) -> None:
    res = runner.invoke(app, ["intent", "fit", "--frames", str(frames_csv), "--k", "0",
                              "--out", str(tmp_path / "m.json")])
    assert res.exit_code == 2 and "k" in res.output
    res = runner.invoke(app, ["intent", "fit", "--frames", str(frames_csv), "--p1", "0.7",
                              "--p2", "0.6", "--out", str(tmp_path / "m.json")])
    assert res.exit_code == 2 and "p1" in res.output


def test_posterior_corrupt_model_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    res = runner.invoke(app, ["intent", "posterior", "--model", str(bad), "--svo", "1",
                              "--ra", "0", "--rv", "0", "--rd", "0"])
    assert res.exit_code == 2 and "corrupt JSON" in res.output and str(bad) in res.output


def test_evaluate_writes_markdown(frames_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / "res" / "intention.md"
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames_csv),
                              "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert "leave-one-case-out" in text and "`bn_frame`" in text and "`logreg_frame`" in text


def test_evaluate_cross_domain(frames_csv: Path, tmp_path: Path) -> None:
    other = tmp_path / "other.csv"
    synthetic_frames(6, 31, separation=1.5, seed=9).to_csv(other, index=False)
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames_csv),
                              "--test-frames", str(other)])
    assert res.exit_code == 0, res.output
    assert "cross-domain" in res.output
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames_csv), "--before-lc"])
    assert res.exit_code == 0 and "up to the lane-change point" in res.output


def test_plot_writes_pngs(frames_csv: Path, model_json: Path, tmp_path: Path) -> None:
    df = pd.read_csv(frames_csv)
    t = (df["frame"] % 1000) * 0.1
    series = pd.DataFrame({
        "case_id": df["case_id"], "frame": df["frame"],
        "ego_x": 100 + 15 * t, "ego_v": 15.0 + 0 * t, "ego_a": 0.5 + 0 * t,
        "ego_y": np.clip(t, 0, 3.6), "tv_x": 90 + 16 * t, "tv_v": 16.0 + 0 * t,
        "tv_a": -0.5 + 0 * t, "tv_y": 3.6 + 0 * t,
    })
    series_csv = tmp_path / "series.csv"
    series.to_csv(series_csv, index=False)
    out = tmp_path / "plots"
    res = runner.invoke(app, ["intent", "plot", "--frames", str(frames_csv), "--out", str(out),
                              "--series", str(series_csv), "--model", str(model_json)])
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["svo_density.png", "posterior_yielding.png", "posterior_passing.png",
                            "timeseries_yielding.png", "timeseries_passing.png",
                            "spacetime_yielding.png", "spacetime_passing.png"])
    for p in out.iterdir():
        data = p.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000


def test_plot_unknown_case_exits_2(frames_csv: Path, tmp_path: Path) -> None:
    res = runner.invoke(app, ["intent", "plot", "--frames", str(frames_csv), "--out",
                              str(tmp_path), "--yield-case", "nope"])
    assert res.exit_code == 2 and "nope" in res.output


def test_bench_last_line() -> None:
    res = runner.invoke(app, ["bench", "intent", "--rows", "20000", "--pyagrum-rows", "50"])
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert lines[-1].startswith("numpy_posteriors_per_s=")
    assert float(lines[-1].split("=")[1]) > 0
    assert any(line.startswith("pyagrum_posteriors_per_s=") for line in lines)
    diff = next(line for line in lines if line.startswith("max_abs_diff="))
    assert float(diff.split("=")[1].split()[0]) < 1e-9


def test_evaluate_scores_per_group(frames_csv: Path, tmp_path: Path) -> None:
    ids = sorted(pd.read_csv(frames_csv)["case_id"].unique())
    groups = tmp_path / "groups.csv"
    pd.DataFrame({"case_id": ids, "g": ["a" if i % 2 else "b" for i in range(len(ids))]}
                 ).to_csv(groups, index=False)
    args = ["intent", "evaluate", "--frames", str(frames_csv)]
    res = runner.invoke(app, [*args, "--groups", str(groups), "--group-by", "g"])
    assert res.exit_code == 0, res.output
    assert "| g | method | cases |" in res.output
    assert "| a | `bn_frame` | 4 |" in res.output and "| b | `logreg_frame` | 4 |" in res.output
    lone = runner.invoke(app, [*args, "--groups", str(groups)])
    assert lone.exit_code == 2 and "--groups and --group-by go together" in lone.output
    bad = runner.invoke(app, [*args, "--groups", str(groups), "--group-by", "zz"])
    assert bad.exit_code == 2 and "no column 'zz'" in bad.output


def test_evaluate_splits_by_group_and_time(frames_csv: Path, tmp_path: Path) -> None:
    """`--split-csv/--split-png`: per group (here: case parity) and per time bin, with the
    pooled row equal to the overall score; without them the output has no per-time-bin scores."""
    df = pd.read_csv(frames_csv)
    cases = tmp_path / "cases.csv"
    ids = sorted(df["case_id"].unique())
    pd.DataFrame({"case_id": ids, "odd": [i % 2 == 1 for i in range(len(ids))]}).to_csv(
        cases, index=False)
    csv, png, md = tmp_path / "s.csv", tmp_path / "s.png", tmp_path / "s.md"
    plain = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames_csv)])
    assert "time before the lane change" not in plain.output
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames_csv), "--groups",
                              str(cases), "--group-by", "odd", "--split-csv", str(csv),
                              "--split-png", str(png), "--out", str(md)])
    assert res.exit_code == 0, res.output
    assert png.read_bytes()[:8] == PNG_MAGIC
    t = pd.read_csv(csv)
    assert set(t["group"].astype(str)) == {"all", "True", "False"}
    # 31-frame cases span -1.5..+1.5 s: no frame in -3..-2 s, so no such row
    assert set(t["time_bin"]) == {"all", "-2..-1 s", "-1..+0 s", "+0..+1 s", "+1..+3 s"}
    pooled = t[(t["group"] == "all") & (t["time_bin"] == "all")]
    assert (pooled["frames"] == len(df)).all() and (pooled["cases"] == len(ids)).all()
    per_bin = t[(t["group"] == "all") & (t["time_bin"] != "all") & (t["method"] == "bn_frame")]
    assert per_bin["frames"].sum() == len(df)  # every frame in one bin
    assert "label_matches_outcome" not in md.read_text() and "Per `odd`" in md.read_text()
    assert "revision: " in md.read_text() and "command: " in md.read_text()


def test_fit_warns_when_a_class_has_too_few_cases():
    """24 yielding cases and 1 passing (the NGSIM sample's counts): a warning naming the class
    and its count; 10 of each: none."""
    import pandas as pd

    from socialdrive.cli.intent import MIN_CLASS_CASES, few_cases_warnings

    def frames(n_yield, n_pass):
        labels = ["yielding"] * n_yield + ["passing"] * n_pass
        return pd.DataFrame({"case_id": [i for i in range(len(labels)) for _ in range(3)],
                             "label": [lab for lab in labels for _ in range(3)]})

    lines = few_cases_warnings(frames(24, 1), "f.csv")
    assert len(lines) == 1 and lines[0].startswith("f.csv: only 1 passing case (of 25)")
    assert few_cases_warnings(frames(MIN_CLASS_CASES, MIN_CLASS_CASES), "f.csv") == []
    both = few_cases_warnings(frames(3, 2), "f.csv")
    assert [ln.split(": only ")[1].split(" (")[0] for ln in both] == ["3 yielding cases",
                                                                      "2 passing cases"]


def test_model_takes_a_packaged_models_name():
    """`--model ngsim` is the packaged ngsim model's file: the same posterior as its path; an
    unknown name is a path that does not exist (exit 2, named)."""
    from typer.testing import CliRunner

    from socialdrive.cli import app
    from socialdrive.intent.default_models import default_model_path
    from tests.cli.refusal import refused

    query = ["--svo", "40", "--ra", "-1", "--rv", "0", "--rd", "10"]
    by_name = CliRunner().invoke(app, ["intent", "posterior", "--model", "ngsim", *query])
    by_path = CliRunner().invoke(app, ["intent", "posterior", "--model",
                                       str(default_model_path("ngsim")), *query])
    assert by_name.exit_code == 0, by_name.output
    assert by_name.output == by_path.output
    sim = CliRunner().invoke(app, ["intent", "posterior", "--model", "sim", *query])
    assert sim.output != by_name.output
    refused(["intent", "posterior", "--model", "ngsimm", *query], "ngsimm", absent="bins")
