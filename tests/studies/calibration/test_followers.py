"""The new follower's response to a lane change (socialdrive.studies.calibration.followers), on a
synthetic scene with a known braking profile, and the `ngsim followers` CLI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.ngsim.store import build_store
from socialdrive.studies.calibration.followers import (
    FOLLOWER_COLUMNS,
    FollowerRule,
    background_sample,
    measure_followers,
    measure_log,
    measure_response,
    moving_average,
    new_follower,
    plot_followers,
)
from tests.cli.refusal import refused
from tests.ngsim.scenes import finish, lanes_with_change, track, write_csv

runner = CliRunner()
FT = 0.3048
BRAKE_FTPS2 = -10.0  # -3.048 m/s^2
BRAKE_FIRST, BRAKE_LAST = 210, 229  # frames of braking (inclusive)


def braking_follower(vid: int = 12, brake: float = BRAKE_FTPS2) -> pd.DataFrame:
    """Lane 2, 45 ft/s from y = 520 ft at frame 100 (970 ft at frame 200, 15 ft behind the
    ego's rear), braking at ``brake`` ft/s^2 on frames 210..229, then cruising."""
    df = track(vid, 100, 300, 2, 520.0, 45.0)
    frames = df["Frame_ID"].to_numpy()
    acc = np.where((frames >= BRAKE_FIRST) & (frames <= BRAKE_LAST), brake, 0.0)
    v = 45.0 + np.r_[0.0, np.cumsum(acc[:-1])] * 0.1  # v(f+1) = v(f) + a(f) dt
    y = 520.0 + np.r_[0.0, np.cumsum(v[:-1] * 0.1 + 0.5 * acc[:-1] * 0.01)]
    df["v_Acc"], df["v_Vel"], df["Local_Y"] = acc, v, y
    return df


def scene(follower: pd.DataFrame) -> pd.DataFrame:
    """Ego 10 changes lane 1 -> 2 at frame 200 (50 ft/s, front at 1000 ft then, 15 ft long)
    behind its leader 11."""
    return finish([track(10, 100, 300, lanes_with_change(100, 101, 1, 2), 500.0, 50.0),
                   track(11, 100, 300, 1, 580.0, 50.0), follower])


@pytest.fixture
def braking_csv(tmp_path: Path) -> Path:
    return write_csv(scene(braking_follower()), tmp_path / "data.csv")


def test_hand_worked_follower_response(braking_csv):
    tables = measure_followers(build_store(braking_csv))
    assert len(tables.followers) == 1, tables.rejected
    row = tables.followers.iloc[0]
    assert list(tables.followers.columns) == list(FOLLOWER_COLUMNS)
    assert (row.ego_id, row.follower_id, row.lc_frame, row.from_lane, row.to_lane) == (
        10, 12, 200, 1, 2)
    assert row.label == "yielding"  # the conflict case of the same changer and follower
    assert row.gap_m == pytest.approx(15 * FT)  # 1000 - 15 - 970 ft
    assert row.time_gap_s == pytest.approx(15 / 45)
    assert row.dv_mps == pytest.approx(-5 * FT)
    assert row.a_ref_mps2 == pytest.approx(0.0)
    # 5-frame centred mean: frames 212..227 average only braking frames
    assert row.a_min_mps2 == pytest.approx(BRAKE_FTPS2 * FT)
    assert row.a_min_raw_mps2 == pytest.approx(BRAKE_FTPS2 * FT)
    assert row.a_min_dv_mps2 == pytest.approx(BRAKE_FTPS2 * FT, abs=1e-6)
    # frame 208's mean holds one braking frame (210): -10/5 ft/s^2 = -0.61 m/s^2 < -0.5;
    # frame 207's holds none
    assert row.onset
    assert row.onset_delay_s == pytest.approx(0.8)
    assert row.onset_from_initiation_s == pytest.approx(3.8)


def test_mild_braking_has_no_onset(tmp_path):
    # -1.5 ft/s^2 = -0.457 m/s^2: never below -0.5
    path = write_csv(scene(braking_follower(brake=-1.5)), tmp_path / "d.csv")
    row = measure_followers(build_store(path)).followers.iloc[0]
    assert not row.onset and math.isnan(row.onset_delay_s)
    assert row.a_min_mps2 == pytest.approx(-1.5 * FT)


def test_onset_relative_to_an_already_braking_follower():
    a = np.r_[np.full(30, -1.0), np.full(5, -1.4), np.full(50, -1.6)]
    m = measure_response(changer_y=100.0, changer_length=5.0, changer_v=20.0, follower_y=80.0,
                         follower_v=25.0, follower_a=a, lc_index=20)
    # reference -1 (indices 10..19, means over 8..21): threshold min(-1, 0) - 0.5 = -1.5.
    # Index 34's mean (32..36) is (-1.4*3 - 1.6*2)/5 = -1.48, index 35's (-1.4*2 - 1.6*3)/5
    # = -1.52: onset 15 frames after the lane-change point
    assert m["a_ref_mps2"] == pytest.approx(-1.0)
    assert m["onset_delay_s"] == pytest.approx(1.5)
    assert m["gap_m"] == pytest.approx(15.0) and m["time_gap_s"] == pytest.approx(0.6)
    assert m["dv_mps"] == pytest.approx(5.0)
    with pytest.raises(ValueError, match="does not cover"):
        measure_response(changer_y=100.0, changer_length=5.0, changer_v=20.0, follower_y=80.0,
                         follower_v=25.0, follower_a=a[:60], lc_index=20)


def test_moving_average_against_a_loop():
    rng = np.random.default_rng(0)
    a = rng.normal(size=40)
    expected = [a[max(i - 2, 0):i + 3].mean() for i in range(len(a))]
    assert np.allclose(moving_average(a, 5), expected)


def test_follower_leaving_the_lane_is_not_measured(tmp_path):
    f = braking_follower()
    f.loc[f["Frame_ID"] >= 240, "Lane_ID"] = 3  # leaves 4 s after the lane-change point
    path = write_csv(scene(f), tmp_path / "d.csv")
    tables = measure_followers(build_store(path))
    assert tables.followers.empty
    assert "follower not seen" in tables.rejected["reason"].iloc[0]


def test_simulator_log_measured_by_the_same_rule():
    n, lc = 120, 30
    t = np.arange(n) * 0.1
    acc = np.where((np.arange(n) >= 40) & (np.arange(n) < 60), -2.0, 0.0)
    tv_speed = 25.0 + np.r_[0.0, np.cumsum(acc[:-1]) * 0.1]
    log = pd.DataFrame({"av_x": 100 + 20 * t, "av_speed": 20.0, "tv_x": 80 + 25 * t,
                        "tv_speed": tv_speed, "tv_acc": acc})
    m = measure_log(log, lc, 5.0)
    assert m is not None
    assert m["gap_m"] == pytest.approx((100 + 20 * 3) - (80 + 25 * 3) - 5.0)
    assert m["dv_mps"] == pytest.approx(5.0)
    assert m["a_min_mps2"] == pytest.approx(-2.0)
    # index 38's mean holds one braking frame (-0.4), index 39's two (-0.8 < -0.5)
    assert m["onset_delay_s"] == pytest.approx(0.9)
    early = measure_log(log, 3, 5.0)  # reference window before the start: padded
    assert early is not None and early["a_ref_mps2"] == pytest.approx(0.0)
    assert measure_log(log, 100, 5.0) is None  # the log ends inside the response window
    ahead = log.assign(tv_x=log["av_x"] + 10)
    assert measure_log(ahead, lc, 5.0) is None


def _stream_log(n: int = 120) -> pd.DataFrame:
    """An AV changing from lane 2 to lane 1 at frame 30 beside a stream of three TVs in lane 1:
    TV 0 12 m ahead of it, TV 1 8 m behind (braking from frame 40), TV 2 30 m behind; the FV
    40 m ahead in lane 2. Speeds constant but TV 1's; centres."""
    t = np.arange(n) * 0.1
    acc = np.where((np.arange(n) >= 40) & (np.arange(n) < 60), -3.0, 0.0)
    tv1_speed = 16.0 + np.r_[0.0, np.cumsum(acc[:-1]) * 0.1]
    tv1_x = 92.0 + np.r_[0.0, np.cumsum(tv1_speed[:-1]) * 0.1] - 16.0 * 3.0
    lane = np.where(np.arange(n) >= 30, 1, 2)
    log = pd.DataFrame({"av_x": 100 + 14 * (t - 3), "av_speed": 14.0, "av_lane": lane,
                        "fv_x": 140 + 14 * (t - 3), "fv_speed": 14.0, "fv_lane": 2,
                        "tv_x": 112 + 14 * (t - 3), "tv_speed": 14.0, "tv_acc": 0.0, "tv_lane": 1,
                        "tv1_x": tv1_x, "tv1_speed": tv1_speed, "tv1_acc": acc, "tv1_lane": 1,
                        "tv2_x": 70 + 14 * (t - 3), "tv2_speed": 14.0, "tv2_acc": 0.0,
                        "tv2_lane": 1})
    return log


def test_new_follower_in_a_stream_by_hand():
    """The TV the AV cuts in front of: the nearest vehicle behind it in its new lane at the
    lane-change frame (TV 1 here, 8 m behind), not TV 0 (ahead) nor TV 2 (further back)."""
    log, lc = _stream_log(), 30
    assert log["tv1_x"].iloc[lc] == pytest.approx(92.0)
    assert new_follower(log, lc) == 1
    m = measure_log(log, lc, 5.0, tv=1)  # TV 1's own columns
    assert m["gap_m"] == pytest.approx(100.0 - 92.0 - 5.0)
    assert m["follower_v_mps"] == pytest.approx(16.0) and m["dv_mps"] == pytest.approx(2.0)
    assert m["a_min_mps2"] == pytest.approx(-3.0)
    # the 5-frame mean at frame 38 holds one braking frame (-0.6 < -0.5): 0.8 s after frame 30
    assert m["onset_delay_s"] == pytest.approx(0.8)
    assert measure_log(log, lc, 5.0, tv=0) is None  # TV 0 is ahead: not the follower
    assert measure_log(log, lc, 5.0, tv=2)["gap_m"] == pytest.approx(100.0 - 70.0 - 5.0)
    # TV 1 in another lane at the lane-change frame: TV 2 is the one behind in the AV's lane
    assert new_follower(log.assign(tv1_lane=0), lc) == 2
    # a tie: the first in road order (TV 1 before TV 2)
    assert new_follower(log.assign(tv2_x=log["tv1_x"]), lc) == 1
    # the FV behind the AV in its new lane, nearer than TV 1: the new follower is no TV
    assert new_follower(log.assign(fv_x=log["av_x"] - 3.0, fv_lane=1), lc) is None
    # ... and further back than TV 1: TV 1 still
    assert new_follower(log.assign(fv_x=log["av_x"] - 20.0, fv_lane=1), lc) == 1
    # no vehicle behind in the new lane
    assert new_follower(log.assign(tv1_lane=0, tv2_lane=0), lc) is None
    # one TV (no tv1_*): TV 0 when it is behind
    one = log.drop(columns=[c for c in log if c.startswith(("tv1_", "tv2_"))])
    assert new_follower(one, lc) is None
    assert new_follower(one.assign(tv_x=log["av_x"] - 6.0), lc) == 0


def test_simulated_stream_followers_are_the_tvs_cut_in_front_of():
    """`dense` (a stream of four): the measured follower is some TV of the stream, the one the
    AV cuts in front of; its label is that TV's intention, as the env's follower_intention."""
    from socialdrive.studies.calibration.simulated import simulated_followers

    sim = simulated_followers(12, "merge", 0, {"preset": "dense"})
    assert len(sim) >= 10  # TV 0's columns alone: 3 of these 12 episodes (TV 0 behind)
    assert (sim["gap_m"] > 0).all() and set(sim["label"]) <= {"yielding", "passing"}


def test_plot_refuses_a_second_sample_without_the_columns(tmp_path, braking_csv):
    f = measure_followers(build_store(braking_csv)).followers
    with pytest.raises(ValueError, match="lacks column"):
        plot_followers(f, tmp_path / "f.png", other=pd.DataFrame({"gap_m": [1.0]}))
    assert plot_followers(f, tmp_path / "f.png", other=f).stat().st_size > 0


def test_bad_rule_refused():
    with pytest.raises(ValueError, match="bad follower rule"):
        FollowerRule(smooth_frames=4)


def test_cli_writes_its_files(braking_csv, tmp_path):
    out = tmp_path / "calib"
    res = runner.invoke(app, ["ngsim", "followers", str(braking_csv), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "followers.csv", "followers.md", "followers.png"]
    table = pd.read_csv(out / "followers.csv")
    assert len(table) == 1 and table["onset_delay_s"].iloc[0] == pytest.approx(0.8)
    md = (out / "followers.md").read_text()
    assert "command: " in md and "revision: " in md and "measured: 1" in md


def test_cli_refuses_bad_output_paths(braking_csv, tmp_path):
    before = braking_csv.read_bytes()
    a_file = tmp_path / "file"
    a_file.write_text("x")
    refused(["ngsim", "followers", str(braking_csv), "--out", str(a_file)],
            "is a file", absent="measured")
    (tmp_path / "o" / "followers.png").mkdir(parents=True)
    refused(["ngsim", "followers", str(braking_csv), "--out", str(tmp_path / "o")],
            "is a directory", absent="measured")
    inp = write_csv(scene(braking_follower()), tmp_path / "followers.csv")
    refused(["ngsim", "followers", str(inp), "--out", str(tmp_path)],
            "is the input PATH", absent="measured")
    refused(["ngsim", "followers", str(tmp_path / "none.csv"), "--out", str(tmp_path / "n")],
            "none.csv", absent="measured")
    assert braking_csv.read_bytes() == before


def test_an_accelerating_follower_that_stops_accelerating_has_no_onset():
    # +1 m/s^2 up to the frame before the lane-change point (index 20), then 0.  Reference:
    # the means of indices 10..19, 1 except index 18's (16..20: 0.8) and 19's (0.6): 0.94.
    # The threshold is min(0.94, 0) - 0.5 = -0.5, not 0.94 - 0.5: no onset.
    a = np.r_[np.full(20, 1.0), np.full(65, 0.0)]
    m = measure_response(changer_y=100.0, changer_length=5.0, changer_v=20.0, follower_y=80.0,
                         follower_v=25.0, follower_a=a, lc_index=20)
    assert m["a_ref_mps2"] == pytest.approx(0.94) and not m["onset"]


def test_background_sample_measures_lane_keeping_windows(braking_csv):
    store = build_store(braking_csv)
    b = background_sample(store, stride=1000)
    # stride 1000: the first frame of each vehicle with a full window, 12 frames after its
    # first (frame 112; the ego's window 100..164 is still in lane 1)
    assert list(b["vehicle_id"]) == [10, 11, 12] and list(b["frame"]) == [112, 112, 112]
    assert not b["onset"].any() and (b["a_min_mps2"] == 0).all()
    b = background_sample(store, stride=1)
    f12 = b[b["vehicle_id"] == 12].set_index("frame")
    # the window starting at the lane-change point is the follower's: same onset
    assert f12.loc[200, "onset_delay_s"] == pytest.approx(0.8)
    ego = b[b["vehicle_id"] == 10]["frame"]
    assert not ego.between(148, 211).any() and {147, 212} <= set(ego)  # none holds its change
