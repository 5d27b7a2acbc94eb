"""The US-101 merge parameters (socialdrive.studies.calibration.us101): a hand-made merge scene
in feet, and the real sample against the committed followers / headways reports."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.ngsim.store import build_store
from socialdrive.studies.calibration.us101 import (
    COLUMNS,
    QUANTITIES,
    parameter_table,
    table_markdown,
)
from tests.ngsim.scenes import finish, lanes_with_change, track, write_csv

FT = 0.3048


def merge_scene():
    """Frames 100..170.  Lane 5: 1 (1000 ft, 50 ft/s), 3 (850 ft, 40 ft/s).  Lane 6: 9 (1000
    ft, 50 ft/s, to frame 170: its last front 1350 ft), changer 7 (920 ft, 45 ft/s) behind 9
    for 40 frames, then in lane 5: the merge's lane-change point is frame 140, 7's front at
    1100 ft, 250 ft before lane 6's last front; its follower 3 (front 1010 ft) accepts
    (1100 - 15 - 1010) / 40 = 1.875 s.  Lane 6 starts at 7's first front, 920 ft; 7's bumper
    gap to 9 is 65 + 5 t ft (t = 0..3 s on the sampled frames 100..130)."""
    return finish([
        track(1, 100, 170, 5, 1000.0, 50.0), track(3, 100, 170, 5, 850.0, 40.0),
        track(9, 100, 170, 6, 1000.0, 50.0),
        track(7, 100, 170, lanes_with_change(40, 31, 6, 5), 920.0, 45.0)])


def test_hand_worked_merge_scene(tmp_path):
    table, notes = parameter_table(build_store(write_csv(merge_scene(), tmp_path / "m.csv")))
    assert list(table.columns) == list(COLUMNS) and list(table["quantity"]) == list(QUANTITIES)
    t = table.set_index("quantity")
    # lane 5 on frames 100, 110, ..., 170: 1 and 3 on all 8, 7 on the last 4
    assert t.loc["target_speed_mps", "n"] == 20
    assert t.loc["target_speed_mps", ["p10", "p50", "p90"]].tolist() == pytest.approx(
        [40 * FT, 45 * FT, 50 * FT])
    assert t.loc["aux_lane_start_m", "p50"] == pytest.approx(920 * FT)
    assert t.loc["aux_lane_end_m", "p50"] == pytest.approx(1350 * FT)
    assert t.loc["merge_before_end_m", "n"] == 1 and notes["merges"] == 1
    assert t.loc["merge_before_end_m", "p50"] == pytest.approx(250 * FT)
    assert t.loc["merge_speed_mps", "p50"] == pytest.approx(45 * FT)
    assert t.loc["accepted_gap_merge_s", "p50"] == pytest.approx(1.875)
    assert t.loc["accepted_gap_s", "n"] == 1
    assert t.loc["aux_gap_m", "n"] == 4
    assert t.loc["aux_gap_m", "p50"] == pytest.approx(72.5 * FT)
    # lane 6 on the sampled frames: 9 on all 8 (50 ft/s), 7 on 100..130 (45 ft/s)
    assert t.loc["aux_speed_mps", ["n", "p50"]].tolist() == pytest.approx([12, 50 * FT])
    # the follower's response window (5 s after frame 140) runs past the scene's end
    assert t.loc["follower_braking_dv_mps2", "n"] == 0 and notes["followers"] == 0


def test_real_sample_agrees_with_the_committed_reports(ngsim_sample):
    """The 37 followers and 43 accepted gaps of results/calibration/followers.md and
    headways.md, their medians (speed-derived braking -2.58, onset 1.10 s, accepted gap 1.00 s),
    lane 5's lognormal (1.42 s, sigma 0.495) and the auxiliary lane's extent."""
    table, notes = parameter_table(build_store(ngsim_sample))
    t = table.set_index("quantity")
    assert (notes["followers"], notes["lane_changes"], notes["merges"]) == (37, 43, 6)
    assert t.loc["follower_braking_dv_mps2", "p50"] == pytest.approx(-2.58, abs=0.005)
    assert t.loc["onset_delay_s", "p50"] == pytest.approx(1.10, abs=0.005)
    assert t.loc["accepted_gap_s", "p50"] == pytest.approx(1.00, abs=0.005)
    assert notes["headway_median_s"] == pytest.approx(1.42, abs=0.005)
    assert notes["headway_sigma"] == pytest.approx(0.495, abs=0.0005)
    assert 180 < t.loc["aux_lane_start_m", "p50"] < t.loc["aux_lane_end_m", "p50"] < 410
    md = table_markdown(table, notes, "command: x", config=None)
    assert md.count("\n| ") == 1 + len(QUANTITIES) and np.isfinite(table["p50"]).all()
