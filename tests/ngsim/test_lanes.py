"""The stable-run lane-change rule on synthetic Lane_ID sequences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from socialdrive.ngsim.lanes import LaneChangeRule, find_lane_changes, lane_runs


def _changes(lanes: list[int], segment: list[int] | None = None, **rule: int):
    lane = np.asarray(lanes)
    seg = np.zeros(len(lane), dtype=np.int32) if segment is None else np.asarray(segment)
    return [(c.row, c.from_lane, c.to_lane, c.flicker_frames)
            for c in find_lane_changes(lane, seg, LaneChangeRule(**rule))]


def test_clean_change():
    assert _changes([1] * 40 + [2] * 40) == [(40, 1, 2, 0)]


def test_flicker_at_the_marking_is_one_change_at_the_first_crossing():
    # Vehicle 6 of the sample, 6 -> 5: 6 6 ... | 5 5 5 6 | 5 5 ...
    lanes = [6] * 57 + [5, 5, 5, 6] + [5] * 269
    assert _changes(lanes) == [(57, 6, 5, 4)]
    lanes = [1] * 35 + [2, 1, 2, 2, 1, 2] + [2] * 35
    assert _changes(lanes) == [(35, 1, 2, 5)]


def test_excursion_and_return_is_no_change():
    assert _changes([1] * 40 + [2] * 5 + [1] * 40) == []
    # Vehicle 104: lane 1 (481 frames), 2 (3), 1 (15), 2 (1): no stable lane-2 run.
    assert _changes([1] * 481 + [2] * 3 + [1] * 15 + [2]) == []


def test_too_short_before_or_after():
    assert _changes([1] * 29 + [2] * 40) == []
    assert _changes([1] * 40 + [2] * 29) == []
    assert _changes([1] * 30 + [2] * 30) == [(30, 1, 2, 0)]


def test_long_flicker_zone_or_foreign_lane_in_it():
    assert _changes([1] * 40 + [2, 1] * 6 + [2] * 40) == []  # 12 frames > 10
    assert _changes([1] * 40 + [2, 1, 1] + [2] * 40) == [(40, 1, 2, 3)]  # zone is 2 1 1
    assert _changes([1] * 40 + [2, 3, 2] + [2] * 40) == []  # lane 3 in the zone


def test_not_adjacent_and_double_change():
    assert _changes([1] * 40 + [3] * 40) == []  # 1 -> 3 jump
    assert _changes([1] * 40 + [2] * 15 + [3] * 40) == []  # middle lane held 1.5 s
    assert _changes([1] * 40 + [2] * 40 + [3] * 40) == [(40, 1, 2, 0), (80, 2, 3, 0)]


def test_runs_do_not_cross_segments_or_vehicles():
    lanes = [1] * 40 + [2] * 40
    assert _changes(lanes, [0] * 40 + [1] * 40) == []  # a frame gap at the change
    assert _changes(lanes, [0] * 30 + [1] * 50) == []


def test_parameters():
    assert _changes([1] * 12 + [2] * 12, min_stay_frames=10) == [(12, 1, 2, 0)]
    assert _changes([1] * 40 + [2, 1] + [2] * 40, max_flicker_frames=1) == []
    with pytest.raises(ValueError):
        LaneChangeRule(min_stay_frames=0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 5), st.integers(1, 60)), min_size=1, max_size=12))
def test_properties(runs):
    lanes = np.concatenate([np.full(n, lane) for lane, n in runs])
    seg = np.zeros(len(lanes), dtype=np.int32)
    rule = LaneChangeRule()
    encoded = lane_runs(lanes, seg)
    assert np.array_equal(np.repeat(encoded.lane, encoded.length), lanes)
    for c in find_lane_changes(lanes, seg, rule):
        h = rule.min_stay_frames
        assert abs(c.from_lane - c.to_lane) == 1
        assert np.all(lanes[c.row - h:c.row] == c.from_lane)  # 30 frames in the old lane
        assert lanes[c.row] == c.to_lane  # the change point is in the new lane
        after = lanes[c.row:c.row + c.flicker_frames + h]
        assert len(after) == c.flicker_frames + h
        assert set(after.tolist()) <= {c.from_lane, c.to_lane}
        assert np.all(after[c.flicker_frames:] == c.to_lane)
