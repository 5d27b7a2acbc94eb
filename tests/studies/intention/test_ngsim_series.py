"""Per-vehicle case series from NGSIM rows, and the NGSIM -> intent pipeline end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.studies.intention.ngsim_series import case_series

runner = CliRunner()


def _traj() -> pd.DataFrame:
    rows = []
    for vid, y0, lat in ((7, 100.0, 1.8), (8, 90.0, 5.4)):
        for f in range(10, 20):
            rows.append({"recording": 1, "vehicle_id": vid, "frame": f, "x": lat,
                         "y": y0 + f, "v": 10.0 + vid, "a": 0.1 * vid})
    return pd.DataFrame(rows)


def test_case_series_swaps_ngsim_axes() -> None:
    cases = pd.DataFrame({"case_id": [3], "recording": [1], "ego_id": [7], "conflict_id": [8],
                          "start_frame": [12], "end_frame": [15]})
    s = case_series(_traj(), cases)
    assert s["frame"].tolist() == [12, 13, 14, 15]
    np.testing.assert_allclose(s["ego_x"], 100.0 + np.arange(12, 16))  # NGSIM y
    np.testing.assert_allclose(s["ego_y"], 1.8)  # NGSIM x (lateral)
    np.testing.assert_allclose(s["tv_v"], 18.0)
    np.testing.assert_allclose(s["tv_a"], 0.8)
    assert (s["case_id"] == 3).all()


def test_case_series_missing_frames_and_columns() -> None:
    cases = pd.DataFrame({"case_id": [0], "recording": [1], "ego_id": [7], "conflict_id": [8],
                          "start_frame": [15], "end_frame": [25]})
    with pytest.raises(ValueError, match="lacks frames"):
        case_series(_traj(), cases)
    with pytest.raises(ValueError, match="missing column"):
        case_series(_traj().drop(columns="v"), cases)


def test_plot_ngsim_and_cases_go_together(tmp_path: Path) -> None:
    frames = tmp_path / "f.csv"
    from socialdrive.intent.synthetic import synthetic_frames

    synthetic_frames(4, 11).to_csv(frames, index=False)
    res = runner.invoke(app, ["intent", "plot", "--frames", str(frames), "--out",
                              str(tmp_path), "--ngsim", str(frames)])
    assert res.exit_code == 2 and "go together" in res.output


def test_ngsim_sample_end_to_end(ngsim_sample: Path, tmp_path: Path) -> None:
    cases, frames = tmp_path / "cases.csv", tmp_path / "frames.csv"
    res = runner.invoke(app, ["ngsim", "cases", str(ngsim_sample), "--out", str(cases),
                              "--frames", str(frames)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["intent", "fit", "--frames", str(frames),
                              "--out", str(tmp_path / "model.json")])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames)])
    assert res.exit_code == 0, res.output
    out = tmp_path / "plots"
    res = runner.invoke(app, ["intent", "plot", "--frames", str(frames), "--out", str(out),
                              "--ngsim", str(ngsim_sample), "--cases", str(cases)])
    assert res.exit_code == 0, res.output
    assert (out / "svo_density.png").is_file()
    assert (out / "spacetime_yielding.png").is_file()
    # lane-change point of the cases table = middle of each frames window (the default)
    c = pd.read_csv(cases)
    assert ((c["start_frame"] + c["end_frame"]) / 2 == c["lc_frame"]).all()
