"""Case extraction rules on small synthetic scenes (see socialdrive.ngsim.cases)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from socialdrive.features.interaction import interaction_features
from socialdrive.ngsim import cases as C
from socialdrive.ngsim.cases import CaseRule, could_conflict
from socialdrive.ngsim.columns import FT_TO_M
from socialdrive.ngsim.pipeline import run_pipeline
from socialdrive.ngsim.reader import read_trajectories
from tests.ngsim.scenes import basic_scene, finish, lanes_with_change, track, write_csv


def _run(tmp_path, scene: pd.DataFrame):
    return run_pipeline(write_csv(scene, tmp_path / "scene.csv"))


def _only_reason(result, ego_id: int = 10) -> str:
    """The rejection reason of the ego's lane change (no case at all)."""
    assert result.counts()["cases"] == 0
    mine = result.rejected[result.rejected.ego_id == ego_id]
    assert len(mine) == 1, result.rejected
    return mine["reason"].iloc[0]


def test_yielding_case(tmp_path):
    result = _run(tmp_path, basic_scene())
    case = result.cases.iloc[0].to_dict()
    assert {k: case[k] for k in ("ego_id", "conflict_id", "leader_id", "from_lane", "to_lane",
                                 "lc_frame", "start_frame", "end_frame", "label")} == {
        "ego_id": 10, "conflict_id": 12, "leader_id": 11, "from_lane": 1, "to_lane": 2,
        "lc_frame": 200, "start_frame": 170, "end_frame": 230, "label": "yielding"}
    assert case["gap_m"] == pytest.approx((20 - 15) * FT_TO_M)  # front gap 20 ft - length
    assert case["closing_speed_mps"] == pytest.approx(0.0)


def test_passing_case(tmp_path):
    # 10 ft/s faster, 20 ft behind the ego's front at initiation (frame 170), 40 ft ahead
    # at completion (frame 230).
    result = _run(tmp_path, basic_scene(y0_ft=410.0, v_ftps=60.0))
    assert result.cases[["conflict_id", "label"]].values.tolist() == [[12, "passing"]]
    assert result.cases["closing_speed_mps"].iloc[0] == pytest.approx(10 * FT_TO_M)


def test_label_is_decided_at_completion_not_at_the_change_point(tmp_path):
    # 10 ft/s faster: 10 ft behind at the change point (frame 200), 20 ft ahead at
    # completion (frame 230) -> passing; starting 20 ft further back it is level with the
    # ego at completion, not ahead -> yielding.
    result = _run(tmp_path, basic_scene(y0_ft=390.0, v_ftps=60.0))
    assert result.cases["label"].tolist() == ["passing"]
    result = _run(tmp_path, basic_scene(y0_ft=370.0, v_ftps=60.0))
    assert result.cases["label"].tolist() == ["yielding"]


def test_far_follower_is_no_conflict(tmp_path):
    assert _only_reason(_run(tmp_path, basic_scene(y0_ft=100.0))) == C.R_NO_CONFLICT


def test_could_conflict_formula():
    rule = CaseRule()  # 6 s horizon, desired gap 2 m + 1 s * v_tv
    assert could_conflict(16.0, 15.0, 15.0, rule)  # 16 < 2 + 15
    assert not could_conflict(18.0, 15.0, 15.0, rule)
    assert could_conflict(60.0, 15.0, 25.0, rule)  # closes 60 m in 6 s
    assert not could_conflict(95.0, 15.0, 25.0, rule)  # 95 - 60 = 35 > 27
    assert could_conflict(-3.0, 20.0, 10.0, rule)  # side by side, even though slower
    assert not could_conflict(3.0, 20.0, 0.0, rule)  # 3 m > 2 m jam gap, standing still


def test_nearest_follower_is_chosen(tmp_path):
    scene = finish([
        track(10, 100, 300, lanes_with_change(100, 101, 1, 2), 500.0, 50.0),
        track(11, 100, 300, 1, 580.0, 50.0),
        track(12, 100, 300, 2, 420.0, 50.0),
        track(13, 100, 300, 2, 470.0, 50.0),
        track(14, 100, 300, 2, 510.0, 50.0),  # ahead of the ego: target-lane leader
    ])
    assert _run(tmp_path, scene).cases["conflict_id"].tolist() == [13]


def test_truck_follower_drops_the_case(tmp_path):
    assert _only_reason(_run(tmp_path, basic_scene(v_class=3))) == C.R_CONFLICT_CLASS


def test_truck_or_motorcycle_ego_is_dropped(tmp_path):
    for v_class in (1, 3):
        scene = basic_scene()
        scene.loc[scene.Vehicle_ID == 10, "v_Class"] = v_class
        assert _only_reason(_run(tmp_path, scene)) == C.R_EGO_CLASS


def test_no_leader(tmp_path):
    scene = finish([
        track(10, 100, 300, lanes_with_change(100, 101, 1, 2), 500.0, 50.0),
        track(12, 100, 300, 2, 480.0, 50.0),
    ])
    assert _only_reason(_run(tmp_path, scene)) == C.R_NO_LEADER


def test_leader_not_in_file(tmp_path):
    scene = basic_scene()
    scene.loc[(scene.Vehicle_ID == 10) & (scene.Frame_ID < 200), "Preceding"] = 999
    assert _only_reason(_run(tmp_path, scene)) == C.R_LEADER_MISSING


@pytest.mark.parametrize(("headway_ft", "reason"), [(10.0, C.R_HIDDEN), (100.0, "")])
def test_unseen_vehicle_between(tmp_path, headway_ft, reason):
    # The follower says its leader is vehicle 998 (not in the file) 10 ft ahead: that is
    # between it and the ego's front (20 ft ahead), so 998, not 12, is the real follower.
    scene = basic_scene()
    tv = scene.Vehicle_ID == 12
    scene.loc[tv, "Preceding"] = 998
    scene.loc[tv, "Space_Headway"] = headway_ft
    result = _run(tmp_path, scene)
    if reason:
        assert _only_reason(result) == reason
    else:
        assert result.counts()["cases"] == 1


def test_follower_leaving_the_lane_or_unobserved(tmp_path):
    leaves = basic_scene()
    leaves.loc[(leaves.Vehicle_ID == 12) & (leaves.Frame_ID >= 220), "Lane_ID"] = 3
    assert _only_reason(_run(tmp_path, leaves)) == C.R_LEAVES_LANE
    short = basic_scene()
    short = short[~((short.Vehicle_ID == 12) & (short.Frame_ID > 225))]
    assert _only_reason(_run(tmp_path, short)) == C.R_UNOBSERVED


def test_no_follower_and_lanes_outside_main(tmp_path):
    assert _only_reason(_run(tmp_path, basic_scene(y0_ft=700.0))) == C.R_NO_FOLLOWER
    scene = finish([
        track(10, 100, 300, lanes_with_change(100, 101, 5, 6), 500.0, 50.0),
        track(11, 100, 300, 5, 580.0, 50.0),
        track(12, 100, 300, 6, 480.0, 50.0),
    ])
    assert _only_reason(_run(tmp_path, scene)) == C.R_LANES


def test_frames_are_the_shared_features_over_the_window(tmp_path):
    scene = basic_scene(y0_ft=410.0, v_ftps=60.0)
    path = write_csv(scene, tmp_path / "scene.csv")
    result = run_pipeline(path)
    frames = result.frames
    assert list(frames.columns) == ["case_id", "frame", "label", "SVO", "RA", "RV", "RD"]
    assert frames["frame"].tolist() == list(range(170, 231))
    assert set(frames["label"]) == {"passing"}
    si = read_trajectories(path)
    ego = si[(si.vehicle_id == 10) & si.frame.between(170, 230)]
    tv = si[(si.vehicle_id == 12) & si.frame.between(170, 230)]
    expected = interaction_features(ego.y, ego.v, ego.a, tv.y, tv.v, tv.a)
    for name in ("SVO", "RA", "RV", "RD"):
        np.testing.assert_array_equal(frames[name].to_numpy(), expected[name])
    # RD = ego minus follower, in metres: +20 ft at initiation, -40 ft at completion.
    assert frames["RD"].iloc[0] == pytest.approx(20 * FT_TO_M, abs=1e-6)
    assert frames["RD"].iloc[-1] == pytest.approx(-40 * FT_TO_M, abs=1e-6)
    assert frames["RV"].iloc[0] == pytest.approx(-10 * FT_TO_M, abs=1e-6)


def test_two_recording_periods_with_the_same_ids_stay_apart(tmp_path):
    # The combined public CSV holds three US-101 periods whose vehicle ids and frames
    # restart; Global_Time - 100 * Frame_ID (the recording) keeps them apart.
    first = basic_scene()
    second = basic_scene(y0_ft=390.0, v_ftps=60.0)
    second["Global_Time"] += 15 * 60 * 1000
    both = pd.concat([first, second], ignore_index=True)
    result = _run(tmp_path, both)
    assert result.stats.recordings == {1118846978900, 1118846978900 + 900_000}
    assert result.cases[["recording", "ego_id", "label"]].values.tolist() == [
        [1118846978900, 10, "yielding"], [1118846978900 + 900_000, 10, "passing"]]


def test_frames_res_from_the_tvs_preceding(tmp_path):
    """RES = TV acceleration minus IDM toward its `Preceding`: free road (0 at its own speed)
    before the ego enters, the ego 20 ft ahead at equal speed after (IDM's wish far below
    -6 m/s^2, clipped: RES = 0 - (-6) = +6), NaN where the `Preceding` is not in the file."""
    scene = basic_scene()
    gone = (scene["Vehicle_ID"] == 12) & scene["Frame_ID"].between(210, 214)
    scene.loc[gone, "Preceding"] = 99  # a vehicle absent from the file
    f = run_pipeline(write_csv(scene, tmp_path / "s.csv"), feature_set="paper+res").frames
    assert list(f.columns) == ["case_id", "frame", "label", "SVO", "RA", "RV", "RD", "RES"]
    res = f.set_index("frame")["RES"]
    np.testing.assert_allclose(res.loc[170:199], 0.0, atol=1e-9)
    np.testing.assert_allclose(res.loc[200:209], 6.0)
    assert res.loc[210:214].isna().all()
    np.testing.assert_allclose(res.loc[215:230], 6.0)
    plain = run_pipeline(write_csv(scene, tmp_path / "p.csv")).frames
    assert "RES" not in plain.columns
