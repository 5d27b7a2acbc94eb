"""The CLI contract of `socialdrive ngsim cases`, `ngsim info` and `bench ngsim`."""

from __future__ import annotations

import pandas as pd
from typer.testing import CliRunner

from socialdrive.cli import app

runner = CliRunner()


def test_cases_contract(ngsim_sample, tmp_path):
    out, frames, rejected = tmp_path / "cases.csv", tmp_path / "frames.csv", tmp_path / "rej.csv"
    res = runner.invoke(app, ["ngsim", "cases", str(ngsim_sample), "--out", str(out),
                              "--frames", str(frames), "--rejected", str(rejected)])
    assert res.exit_code == 0, res.output
    assert "cases: 25 (yielding 24, passing 1)" in res.output
    cases = pd.read_csv(out)
    assert {"ego_id", "conflict_id", "lc_frame", "start_frame", "end_frame",
            "label"} <= set(cases.columns)
    assert set(cases["label"]) == {"yielding", "passing"}
    row = cases[cases.ego_id == 115].iloc[0]
    assert (row.conflict_id, row.lc_frame, row.start_frame, row.end_frame, row.label) == (
        116, 523, 493, 553, "passing")
    table = pd.read_csv(frames)
    assert list(table.columns) == ["case_id", "frame", "label", "SVO", "RA", "RV", "RD"]
    assert len(table) == 61 * len(cases)
    assert set(table["case_id"]) == set(cases["case_id"])
    assert "reason" in pd.read_csv(rejected).columns
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cases.csv", "frames.csv", "rej.csv"]


def test_cases_without_frames(ngsim_sample, tmp_path):
    res = runner.invoke(app, ["ngsim", "cases", str(ngsim_sample), "--out",
                              str(tmp_path / "sub" / "c.csv")])
    assert res.exit_code == 0, res.output
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["c.csv"]


def test_bad_input_exits_2_and_keeps_old_output(ngsim_sample, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("Vehicle_ID,Frame_ID\n1,2\n")
    out = tmp_path / "cases.csv"
    out.write_text("old\n")
    res = runner.invoke(app, ["ngsim", "cases", str(bad), "--out", str(out)])
    assert res.exit_code == 2
    assert "bad.csv: line 1:" in res.output and "Lane_ID" in res.output
    assert out.read_text() == "old\n"
    res = runner.invoke(app, ["ngsim", "cases", str(tmp_path / "none.csv"), "--out", str(out)])
    assert res.exit_code == 2


def test_info(ngsim_sample):
    res = runner.invoke(app, ["ngsim", "info", str(ngsim_sample)])
    assert res.exit_code == 0, res.output
    assert "65535 rows kept" in res.output
    assert "vehicles=149 frames=8..1144" in res.output


def test_bench_small(ngsim_sample):
    res = runner.invoke(app, ["bench", "ngsim", "--rows", "140000", "--sample",
                              str(ngsim_sample), "--chunksize", "50000"])
    assert res.exit_code == 0, res.output
    assert "rows=140000" in res.output
    # Two whole copies of the sample (25 cases each) and a part of a third.
    cases = int(res.output.split("cases=")[1].split()[0])
    assert 50 <= cases <= 75
    assert "rows_per_s=" in res.output and "peak_rss_mb=" in res.output
