"""Lane-change conflict cases on the real US-101 sample (paper Section V)."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.features.interaction import interaction_features
from socialdrive.ngsim import cases as C
from socialdrive.ngsim.pipeline import run_pipeline
from socialdrive.ngsim.reader import read_trajectories


@pytest.fixture(scope="module")
def result(ngsim_sample):
    return run_pipeline(ngsim_sample)


@pytest.fixture(scope="module")
def si(ngsim_sample):
    return read_trajectories(ngsim_sample)


def test_the_papers_passing_example(result):
    """Ego 115 (lane 1 -> 2), conflicting vehicle 116, lane-change point 523, passing."""
    case = result.cases[(result.cases.ego_id == 115) & (result.cases.lc_frame == 523)]
    assert len(case) == 1
    row = case.iloc[0]
    assert (row.conflict_id, row.from_lane, row.to_lane) == (116, 1, 2)
    assert (row.start_frame, row.end_frame) == (493, 553)
    assert row.label == "passing"
    assert row.leader_id == 104


def test_sample_totals(result):
    """25 cases on the sample: 24 yielding, 1 passing (115/116); 53 lane changes found."""
    assert result.counts() == {"cases": 25, "yielding": 24, "passing": 1}
    assert result.cases.loc[result.cases.label == "passing", "ego_id"].tolist() == [115]
    assert len(result.cases) + len(result.rejected) == 53
    reasons = result.rejected["reason"].value_counts().to_dict()
    assert reasons[C.R_LANES] == 14
    assert reasons[C.R_NO_LEADER] == 1  # vehicle 2, 2 -> 1 at frame 207


def test_cases_obey_the_rules(result, si):
    """Re-check every case against the trajectories, independently of the pipeline."""
    by_key = si.set_index(["vehicle_id", "frame"])
    for case in result.cases.itertuples():
        ego = by_key.loc[case.ego_id].loc[case.start_frame:case.end_frame]
        tv = by_key.loc[case.conflict_id].loc[case.start_frame:case.end_frame]
        assert len(ego) == len(tv) == 61
        assert ego.loc[case.start_frame:case.lc_frame - 1, "lane"].eq(case.from_lane).all()
        assert ego.loc[case.lc_frame, "lane"] == case.to_lane
        assert ego.loc[case.end_frame, "lane"] == case.to_lane
        assert abs(case.from_lane - case.to_lane) == 1 and {case.from_lane, case.to_lane} <= {
            1, 2, 3, 4, 5}
        assert ego["v_class"].iloc[0] == 2 and tv["v_class"].iloc[0] == 2
        assert tv["lane"].eq(case.to_lane).all()
        assert tv.loc[case.start_frame, "y"] < ego.loc[case.start_frame, "y"]
        ahead = tv.loc[case.end_frame, "y"] > ego.loc[case.end_frame, "y"]
        assert case.label == ("passing" if ahead else "yielding")
        assert ego.loc[case.start_frame, "preceding"] == case.leader_id
        # Nobody else in the target lane between the follower and the ego at initiation.
        at = si[(si.frame == case.start_frame) & (si.lane == case.to_lane)]
        y_tv, y_ego = tv.loc[case.start_frame, "y"], ego.loc[case.start_frame, "y"]
        between = at[(at.y > y_tv) & (at.y < y_ego)]
        assert between.empty, case


def test_frames_table(result, si):
    frames = result.frames
    assert list(frames.columns) == ["case_id", "frame", "label", "SVO", "RA", "RV", "RD"]
    assert len(frames) == 61 * len(result.cases)
    assert frames.groupby("case_id").size().eq(61).all()
    assert np.isfinite(frames[["SVO", "RA", "RV", "RD"]].to_numpy()).all()
    assert frames["SVO"].between(0, 90).all()
    case = result.cases[result.cases.ego_id == 115].iloc[0]
    rows = frames[frames.case_id == case.case_id]
    ego = si[(si.vehicle_id == 115) & si.frame.between(493, 553)]
    tv = si[(si.vehicle_id == 116) & si.frame.between(493, 553)]
    expected = interaction_features(ego.y, ego.v, ego.a, tv.y, tv.v, tv.a)
    for name in ("SVO", "RA", "RV", "RD"):
        np.testing.assert_allclose(rows[name].to_numpy(), expected[name], rtol=0, atol=1e-12)
    # 116 passes 115: ego ahead (RD > 0) at initiation, behind (RD < 0) at completion.
    assert rows["RD"].iloc[0] > 0 > rows["RD"].iloc[-1]
    assert rows["RV"].iloc[0] < 0  # 116 is faster at initiation
