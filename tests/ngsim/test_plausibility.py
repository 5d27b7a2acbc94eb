"""Impossible NGSIM data is refused, and data that real files can hold is kept
with a warning: speeds (all zero, mostly negative, a few negative) and lengths in metres
labelled as feet."""

from __future__ import annotations

import gzip
import re
import warnings

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.ngsim import errors
from socialdrive.ngsim.errors import NgsimFormatError
from socialdrive.ngsim.pipeline import run_pipeline
from socialdrive.ngsim.reader import read_trajectories
from socialdrive.ngsim.store import build_store
from tests.ngsim.scenes import basic_scene, write_csv

runner = CliRunner()
SCENE = basic_scene()
#: Native columns in feet (or ft/s, ft/s^2): what a metric file would hold in metres.
LENGTH_COLUMNS = ("Local_X", "Local_Y", "Global_X", "Global_Y", "v_Length", "v_Width",
                  "v_Vel", "v_Acc", "Space_Headway")


def _line(row_index: int) -> int:
    """File line of a row of SCENE written by write_csv (header is line 1)."""
    return row_index + 2


def test_all_zero_speeds_are_refused(tmp_path):
    scene = SCENE.assign(v_Vel=0.0)
    path = write_csv(scene, tmp_path / "still.csv")
    with pytest.raises(NgsimFormatError, match=r"column v_Vel: every v_Vel is 0 \(603 rows\)"):
        run_pipeline(path)


def test_mostly_negative_speeds_are_refused(tmp_path):
    scene = SCENE.assign(v_Vel=-SCENE["v_Vel"])  # the sign of the whole column flipped
    path = write_csv(scene, tmp_path / "neg.csv")
    with pytest.raises(NgsimFormatError) as info:
        run_pipeline(path)
    message = str(info.value)
    assert "603 of 603 rows (100.0 %) have a negative v_Vel" in message
    assert f"first at line 2: {-float(SCENE['v_Vel'].iloc[0]):g} ft/s" in message
    assert "np." not in message


def test_a_few_negative_speeds_are_kept_with_a_warning(tmp_path):
    scene = SCENE.copy()
    rows = [40, 300]  # 2 of 603 rows: tracking noise
    scene.loc[rows, "v_Vel"] = [-0.3, -1.2]
    path = write_csv(scene, tmp_path / "noise.csv")
    with pytest.warns(errors.NgsimDataWarning) as record:
        result = run_pipeline(path)
    assert len(record) == 1
    message = str(record[0].message)
    assert message.startswith(f"{path}: 2 row(s) with a negative v_Vel (first at line "
                              f"{_line(40)}: -0.3 ft/s)"), message
    assert result.stats.negative_speeds == 2
    assert result.stats.first_negative_speed_line == _line(40)
    assert "2 negative speed(s) kept (first at line 42)" in result.stats.summary()
    assert result.counts()["cases"] == 1  # the rows are kept


def test_cli_prints_the_warning_and_succeeds(tmp_path):
    scene = SCENE.copy()
    scene.loc[7, "v_Vel"] = -0.5
    path = write_csv(scene, tmp_path / "noise.csv")
    res = runner.invoke(app, ["ngsim", "cases", str(path), "--out", str(tmp_path / "c.csv")])
    assert res.exit_code == 0, res.output
    assert f"warning: {path}: 1 row(s) with a negative v_Vel (first at line 9" in res.output


def test_the_real_sample_has_no_warning(ngsim_sample):
    with warnings.catch_warnings():
        warnings.simplefilter("error", errors.NgsimDataWarning)
        store = build_store(ngsim_sample)
    assert store.stats.negative_speeds == 0


def _in_metres(frame: pd.DataFrame) -> pd.DataFrame:
    out = frame.copy()
    for c in LENGTH_COLUMNS:
        out[c] = (out[c] * 0.3048).round(3)
    return out


def _medians_in_message(message: str) -> dict[str, float]:
    return {name: float(v) for name, v in
            re.findall(r"median (v_Length|v_Width|lane spacing) ([\d.]+) ft", message)}


def test_a_metric_scene_is_refused_with_its_medians(tmp_path):
    metric = _in_metres(SCENE)
    path = write_csv(metric, tmp_path / "metres.csv")
    with pytest.raises(NgsimFormatError, match="look like metres, not feet") as info:
        run_pipeline(path)
    got = _medians_in_message(str(info.value))
    # independent reference: pandas medians of the metric columns
    lane_x = metric.groupby("Lane_ID")["Local_X"].median()
    assert got["v_Length"] == pytest.approx(metric["v_Length"].median(), abs=0.051)
    assert got["v_Width"] == pytest.approx(metric["v_Width"].median(), abs=0.051)
    assert got["lane spacing"] == pytest.approx(lane_x[2] - lane_x[1], abs=0.11)
    assert str(info.value).count("below") == 3


def test_the_real_sample_in_metres_is_refused(ngsim_sample, tmp_path):
    sample = pd.read_csv(ngsim_sample)
    path = write_csv(_in_metres(sample), tmp_path / "metres.csv.gz", gz=True)
    with pytest.raises(NgsimFormatError, match="look like metres") as info:
        build_store(path)
    got = _medians_in_message(str(info.value))
    cars = sample[sample.v_Class != 1]
    assert got["v_Length"] == pytest.approx(cars["v_Length"].median() * 0.3048, abs=0.051)
    assert got["v_Width"] == pytest.approx(cars["v_Width"].median() * 0.3048, abs=0.051)
    assert 3.0 < got["lane spacing"] < 4.0  # 12 ft lanes are 3.7 m


def test_the_real_sample_in_feet_passes_and_its_medians(ngsim_sample):
    from socialdrive.ngsim.validate import Plausibility, ReadStats

    sample = pd.read_csv(ngsim_sample)
    p = Plausibility()
    p.add(sample.assign(line=np.arange(2, len(sample) + 2)), ReadStats())
    m = p.medians()
    assert m["v_Length"] == pytest.approx(sample["v_Length"].median(), abs=0.051)  # 16.5 ft
    main = sample[sample.Lane_ID.between(1, 6)].groupby("Lane_ID")["Local_X"].median()
    assert m["lane spacing"] == pytest.approx(np.median(np.diff(main.to_numpy())), abs=0.11)
    assert len(read_trajectories(ngsim_sample)) == 65535


def test_one_odd_statistic_alone_is_not_refused(tmp_path):
    # 6 ft vehicles, but 6 ft wide and in 12 ft lanes: one signal alone does not make the
    # file metric.
    scene = SCENE.assign(v_Length=6.0)
    assert run_pipeline(write_csv(scene, tmp_path / "short.csv")).stats.rows == 603


def test_cli_refuses_a_metric_file(tmp_path):
    path = tmp_path / "m.csv.gz"
    with gzip.open(path, "wt") as fh:
        fh.write(_in_metres(SCENE).to_csv(index=False))
    res = runner.invoke(app, ["ngsim", "cases", str(path), "--out", str(tmp_path / "c.csv")])
    assert res.exit_code == 2
    assert f"error: {path}: the lengths look like metres, not feet" in res.output
    assert not (tmp_path / "c.csv").exists()
