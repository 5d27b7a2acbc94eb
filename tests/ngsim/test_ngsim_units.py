"""SI conversion of known rows of the real sample (feet, ft/s, ms -> m, m/s, s)."""

from __future__ import annotations

import pytest

from socialdrive.ngsim.columns import FT_TO_M
from socialdrive.ngsim.reader import read_trajectories


@pytest.fixture(scope="module")
def sample(ngsim_sample):
    return read_trajectories(ngsim_sample)


def test_first_row_of_vehicle_2(sample):
    # Sample line 2: 2,13,437,1118846980200,16.467,35.381,6451137.641,1873344.962,
    #                14.5,4.9,2,40.0,0.0,2,0,0,0.0,0.0
    row = sample.iloc[0]
    assert (row["vehicle_id"], row["frame"], row["line"]) == (2, 13, 2)
    assert row["x"] == pytest.approx(16.467 * 0.3048)  # lateral, 5.019 m
    assert row["y"] == pytest.approx(10.7841288)  # longitudinal: 35.381 ft
    assert row["global_x"] == pytest.approx(6451137.641 * 0.3048)
    assert row["length"] == pytest.approx(4.4196)  # 14.5 ft
    assert row["width"] == pytest.approx(1.49352)  # 4.9 ft
    assert row["v"] == pytest.approx(12.192)  # 40 ft/s
    assert row["t"] == pytest.approx(1.3)  # frame 13 * 0.1 s
    assert row["t_global"] == pytest.approx(1118846980.2)
    assert row["recording"] == 1118846978900  # README: Global_Time = this + 100 * Frame_ID
    assert (row["lane"], row["v_class"], row["total_frames"]) == (2, 2, 437)


def test_ego_115_at_the_lane_change_point(sample):
    row = sample[(sample.vehicle_id == 115) & (sample.frame == 523)].iloc[0]
    assert row["lane"] == 2  # first frame in lane 2
    assert row["y"] == pytest.approx(1149.690 * FT_TO_M)
    assert row["x"] == pytest.approx(12.933 * FT_TO_M)


def test_units_are_consistent_over_the_whole_sample(sample):
    # Speed is the time derivative of the longitudinal position, in the same units:
    # sum of v * 0.1 s over a vehicle's frames ~ its distance travelled (within 2 %).
    for vid in (2, 115, 116):
        t = sample[sample.vehicle_id == vid]
        travelled = t["y"].iloc[-1] - t["y"].iloc[0]
        integrated = (t["v"].iloc[:-1] * 0.1).sum()
        assert integrated == pytest.approx(travelled, rel=0.02), vid
    assert sample["y"].max() < 700  # the US-101 study area is about 640 m long
    assert 20 < sample["v"].max() < 40  # m/s on a freeway, not ft/s
