"""`ngsim followers --sim-config JSON --sim-label NAME` (repeatable): the parsing,
the per-config table of followers.md, and the overlay outputs (small episode counts)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.cli.ngsim import sim_configs
from socialdrive.studies.calibration.followers import (
    SUMMARY_QUANTITIES,
    measure_response,
    others_markdown,
)
from socialdrive.studies.calibration.simulated import SIM_COLUMNS
from socialdrive.studies.calibration.simulated import simulated_table as sim_table
from tests.cli.refusal import refused
from tests.ngsim.scenes import write_csv
from tests.studies.calibration.test_followers import braking_follower, scene

runner = CliRunner()
BOUNDED = '{"tv_passer_max_decel": 2, "tv_intention": "passing"}'


@pytest.fixture
def braking_csv(tmp_path: Path) -> Path:
    return write_csv(scene(braking_follower()), tmp_path / "data.csv")


def test_sim_configs_parsing():
    assert sim_configs([], [], 0) is None and sim_configs([], [], 5) is None
    assert sim_configs(["{}"], [], 5) == [("sim", {})]
    assert sim_configs([], ["mine"], 5) == [("mine", {})]  # names the default config
    assert sim_configs(["{}", BOUNDED], [], 5) == [
        ("sim1", {}), ("sim2", json.loads(BOUNDED))]
    assert sim_configs(["{}", BOUNDED], ["a", "b"], 5)[1] == ("b", json.loads(BOUNDED))
    with pytest.raises(ValueError, match=r"--sim-config: unknown config key\(s\) \['tv_spee'\]"):
        sim_configs(['{"tv_spee": 1}'], [], 5)
    with pytest.raises(ValueError, match="--sim-config must be a JSON object"):
        sim_configs(["[1]"], [], 5)
    with pytest.raises(ValueError, match="--sim-config 'x' is not JSON"):
        sim_configs(["x"], [], 5)
    with pytest.raises(ValueError, match="1 --sim-label for 2 --sim-config"):
        sim_configs(["{}", "{}"], ["a"], 5)
    with pytest.raises(ValueError, match="distinct"):
        sim_configs(["{}", "{}"], ["a", "a"], 5)
    with pytest.raises(ValueError, match="need --sim-episodes"):
        sim_configs(["{}"], [], 0)


def test_sim_columns_are_the_measurement_keys():
    m = measure_response(changer_y=100.0, changer_length=5.0, changer_v=20.0, follower_y=80.0,
                         follower_v=25.0, follower_a=np.zeros(80), lc_index=20)
    assert list(SIM_COLUMNS) == ["seed", "label", "lc_frame", *m]


def _sample(gaps: list[float]) -> pd.DataFrame:
    n = len(gaps)
    return pd.DataFrame({q: np.asarray(gaps) * (i + 1) for i, q in enumerate(SUMMARY_QUANTITIES)}
                        | {"seed": range(n)}).assign(label="")


def test_others_table_one_column_per_config():
    a, b = _sample([1.0, 2.0, 3.0, 4.0, 5.0]), _sample([])
    lines = others_markdown([("left", a, "config {}"), ("right", b, "config {x}")])
    assert "- left: 5 lane changes; config {}" in lines
    assert "- right: 0 lane changes; config {x}" in lines
    assert "| quantity | left | right |" in lines
    # gap_m = [1..5]: median 3, p10 1.4, p90 4.6 (linear); time_gap_s twice that
    assert "| gap_m | 3.00 [1.40, 4.60] (5) | - (0) |" in lines
    assert "| time_gap_s | 6.00 [2.80, 9.20] (5) | - (0) |" in lines
    t = sim_table([("left", a, ""), ("right", b, "")])
    assert list(t.columns)[0] == "config" and list(t["config"]) == ["left"] * 5


def test_cli_bad_sim_config_exits_2_naming_the_key(braking_csv, tmp_path):
    refused(["ngsim", "followers", str(braking_csv), "--out", str(tmp_path / "o"),
             "--sim-episodes", "2", "--sim-config", '{"tv_spee": 1}'],
            "--sim-config", "tv_spee", absent="measured")
    refused(["ngsim", "followers", str(braking_csv), "--out", str(tmp_path / "o"),
             "--sim-config", "{}"], "--sim-episodes", absent="measured")
    assert not (tmp_path / "o").exists()


def test_cli_overlays_each_config(braking_csv, tmp_path):
    out = tmp_path / "o"
    res = runner.invoke(app, [
        "ngsim", "followers", str(braking_csv), "--out", str(out), "--sim-episodes", "12",
        "--sim-config", "{}", "--sim-label", "default", "--sim-config", BOUNDED,
        "--sim-label", "passers at 2"])
    assert res.exit_code == 0, res.output
    sim = pd.read_csv(out / "followers_sim.csv")
    assert list(sim.columns) == ["config", *SIM_COLUMNS]
    assert set(sim["config"]) == {"default", "passers at 2"}, sim
    md = (out / "followers.md").read_text()
    assert "| quantity | default | passers at 2 |" in md
    assert '- passers at 2: ' in md and '"tv_passer_max_decel": 2' in md
    assert "Second sample" not in md
    bounded = sim[sim["config"] == "passers at 2"]
    assert (bounded["a_min_mps2"] >= -2 - 1e-9).all()  # the config reached the episodes
    assert (sim[sim["config"] == "default"]["a_min_mps2"] < -2).any()
    assert (out / "followers.png").stat().st_size > 0


def test_cli_default_output_has_no_config_column(braking_csv, tmp_path):
    out = tmp_path / "o"
    res = runner.invoke(app, ["ngsim", "followers", str(braking_csv), "--out", str(out),
                              "--sim-episodes", "12"])
    assert res.exit_code == 0, res.output
    assert list(pd.read_csv(out / "followers_sim.csv").columns) == list(SIM_COLUMNS)
    assert "Second sample (sim), same rule" in (out / "followers.md").read_text()
