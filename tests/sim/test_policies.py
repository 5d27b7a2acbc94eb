"""The scripted policies' kernel (`socialdrive.sim.policies`) on hand-worked states, and the two
backends' wrappers around it."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.sim.actions import FASTER, IDLE, LANE_LEFT, SLOWER
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.simulator import BatchSimulator
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.policies import (
    LANE_CROSSING_TIME,
    SAFE_TIME_GAP,
    PasserModel,
    PolicyState,
    cautious_actions,
    keep_actions,
    merge_actions,
    oracle_actions,
    passer_model,
    policy_kernel,
    trusting_actions,
    wary_actions,
)
from tests.sim.helpers import make_env

#: a passer model worked by hand below: brakes at most 2.5 m/s^2, 1.5 s after the decision
PASSER = PasserModel(decel=2.5, delay=1.5)


def _state(rows, start_lane=2, yields=None, passer=PASSER):
    """rows: (av_x, fv_x, tv_x, av_v, fv_v, tv_v, av_target_lane) per env; yields: per env."""
    r = np.array(rows, dtype=float)
    target = np.stack([r[:, 6], np.full(len(r), start_lane), np.full(len(r), start_lane - 1)], 1)
    tv_yields = None if yields is None else np.array(yields, dtype=bool)[:, None]
    return PolicyState(x=r[:, 0:3], v=r[:, 3:6], target_lane=target.astype(np.int64),
                       start_lane=start_lane, tv_yields=tv_yields, passer=passer)


def test_keep_slows_down_behind_a_close_or_closing_fv():
    s = _state([
        (0, 14, -100, 25, 25, 25, 2),  # bumper gap 9 m < 10 m: SLOWER
        (0, 25, -100, 30, 20, 25, 2),  # gap 20 m, closing 10 m/s: ttc 2 s < 3 s: SLOWER
        (0, 25, -100, 25, 20, 25, 2),  # gap 20 m, closing 5 m/s: ttc 4 s: IDLE
        (0, 25, -100, 20, 25, 25, 2),  # gap 20 m, opening: IDLE
    ])
    np.testing.assert_array_equal(keep_actions(s), [SLOWER, SLOWER, IDLE, IDLE])


def test_merge_decisions():
    s = _state([
        (0, 100, -20, 25, 25, 25, 2),  # TV 20 m behind (gap 15), as fast: v_rel 0: LANE_LEFT
        (0, 100, -20, 25, 25, 30, 2),  # dv 5: 25 / (2 * 11) = 1.14 <= 3: LANE_LEFT
        (0, 100, -20, 25, 25, 35, 2),  # dv 10: 100 / 22 = 4.5 > 3: wait, FV far: IDLE
        (0, 100, -8, 25, 25, 25, 2),  # gap 3 m < 4 m: IDLE
        (0, 100, 12, 25, 25, 25, 2),  # TV 12 m ahead (gap 7), as fast: LANE_LEFT behind it
        (0, 100, 12, 25, 25, 20, 2),  # ahead but slower: IDLE
        (0, 100, -20, 25, 25, 30, 1),  # changing, TV behind, 25 < 29.5: FASTER
        (0, 100, -20, 29.5, 25, 30, 1),  # changing at 29.5 m/s: IDLE
        (0, 100, 20, 25, 25, 30, 1),  # changing, TV ahead: IDLE
        (0, 12, -8, 25, 25, 25, 2),  # no gap, FV 7 m ahead: SLOWER
    ])
    np.testing.assert_array_equal(merge_actions(s), [LANE_LEFT, LANE_LEFT, IDLE, IDLE, LANE_LEFT,
                                                      IDLE, FASTER, IDLE, IDLE, SLOWER])


def test_random_streams_are_unchanged():
    """The highway policy's draws are `default_rng(seed).integers(5)` one at a time."""
    env = make_env()
    env.reset(seed=0)
    p = make_policy("random", seed=7)
    ref = np.random.default_rng(7)
    assert [p(env.unwrapped) for _ in range(50)] == [int(ref.integers(5)) for _ in range(50)]
    sim = BatchSimulator(4)
    q, ref = make_batch_policy("random", seed=3), np.random.default_rng(3)
    for _ in range(5):
        np.testing.assert_array_equal(q(sim), ref.integers(5, size=4))


def test_unknown_policy_names_the_allowed_ones():
    with pytest.raises(ValueError, match=r"unknown policy 'brave'; allowed: \['merge', 'keep', 'random'\]"):
        policy_kernel("brave")


def test_cautious_decisions():
    """In front only when the TV, not faster, is MERGE_GAP + 1.5 s at its speed behind (bumper)."""
    assert SAFE_TIME_GAP == 1.5
    s = _state([
        (0, 200, -20, 25, 25, 25, 2),  # gap 15 m < 4 + 1.5 * 25 = 41.5: wait (merge: LANE_LEFT)
        (0, 200, -46.5, 25, 25, 25, 2),  # gap 41.5 m, as fast: LANE_LEFT
        (0, 200, -46.4, 25, 25, 25, 2),  # gap 41.4 m: IDLE
        (0, 200, -40, 25, 25, 20, 2),  # TV at 20 m/s: 4 + 30 = 34 <= gap 35: LANE_LEFT
        (0, 200, -100, 25, 25, 25.5, 2),  # far but faster: IDLE
        (0, 200, 12, 25, 25, 25, 2),  # TV gone by (gap 7), as fast: LANE_LEFT behind it
        (0, 200, 12, 25, 25, 20, 2),  # ahead but slower: IDLE
        (0, 12, -20, 25, 25, 25, 2),  # no gap, FV 7 m ahead: SLOWER
        (0, 200, -20, 25, 25, 30, 1),  # changing, TV behind, 25 < 29.5: FASTER
    ])
    np.testing.assert_array_equal(cautious_actions(s), [IDLE, LANE_LEFT, IDLE, LANE_LEFT, IDLE,
                                                         LANE_LEFT, IDLE, SLOWER, FASTER])
    np.testing.assert_array_equal(merge_actions(s)[[0, 2]], [LANE_LEFT, LANE_LEFT])


def test_oracle_trusts_the_yielders_and_is_wary_of_the_passers():
    """Passer model 2.5 m/s^2 after 1.5 s. Row 1: bumper gap 15, slack 11, dv 5: a passer
    closes 5 * 1.5 + 25 / 5 = 12.5 m > 11: refused; a yielder (25 / 22 <= 3): accepted."""
    rows = [(0, 200, -20, 25, 25, 25, 2), (0, 200, -20, 25, 25, 30, 2), (0, 200, 12, 25, 25, 25, 2),
            (0, 200, -50, 25, 25, 24, 2), (0, 200, -30, 25, 25, 30, 2)]
    yielding = _state(rows, yields=[True] * 5)
    passing = _state(rows, yields=[False] * 5)
    np.testing.assert_array_equal(oracle_actions(yielding), [LANE_LEFT] * 5)
    # row 4: gap 25, slack 21 >= 12.5: a passer leaves room enough (cautious would want 41.5 m)
    np.testing.assert_array_equal(oracle_actions(passing), [LANE_LEFT, IDLE, LANE_LEFT, LANE_LEFT,
                                                            LANE_LEFT])
    np.testing.assert_array_equal(wary_actions(passing), oracle_actions(passing))
    np.testing.assert_array_equal(cautious_actions(passing), [IDLE, IDLE, LANE_LEFT, LANE_LEFT, IDLE])
    mixed = _state(rows, yields=[True, False, False, True, False])
    np.testing.assert_array_equal(oracle_actions(mixed), [LANE_LEFT, IDLE, LANE_LEFT, LANE_LEFT,
                                                          LANE_LEFT])
    # the bound and the delay both count: at 2.5 m/s^2 with no delay, 5 m closes within 11 m
    quick = _state(rows, yields=[False] * 5, passer=PasserModel(decel=2.5, delay=0.0))
    assert oracle_actions(quick)[1] == LANE_LEFT
    hard = _state(rows, yields=[False] * 5, passer=PasserModel(decel=6.0, delay=1.5))
    assert oracle_actions(hard)[1] == LANE_LEFT  # 7.5 + 25 / 12 = 9.58 <= 11
    with pytest.raises(ValueError, match="true intention"):
        oracle_actions(_state(rows))


def test_trusting_is_merge_with_the_brake_and_names_resolve():
    """The rule is the reference: `trusting` (the VOI's) is `merge` plus the post-merge brake;
    `merge` (the probe of record) keeps the rule without it."""
    assert policy_kernel("trusting") is trusting_actions
    assert policy_kernel("merge") is merge_actions
    assert policy_kernel("cautious") is cautious_actions
    assert policy_kernel("oracle") is oracle_actions


def test_both_backends_give_the_policies_the_true_intention():
    from socialdrive.sim.batch.policies import policy_state as batch_state
    from socialdrive.sim.highway.arrays import policy_state

    for intention in ("yielding", "passing"):
        env = make_env(tv_intention=intention)
        env.reset(seed=0)
        np.testing.assert_array_equal(policy_state(env).tv_yields, [[intention == "yielding"]])
    sim = BatchSimulator(3)
    sim.intention[:] = ["yielding", "passing", "yielding"]
    np.testing.assert_array_equal(batch_state(sim).tv_yields, [[True], [False], [True]])


def _stream(rows, start_lane=2, yields=None, passer=PASSER):
    """rows: (av_x, av_v, av_target_lane, [(tv_x, tv_v), ...]) per env, FV 200 m ahead at 25 m/s;
    yields: per env, one bool per TV."""
    x = np.array([[r[0], 200.0, *(t[0] for t in r[3])] for r in rows])
    v = np.array([[r[1], 25.0, *(t[1] for t in r[3])] for r in rows])
    k = x.shape[1] - 2
    target = np.array([[r[2], start_lane] + [start_lane - 1] * k for r in rows], dtype=np.int64)
    return PolicyState(x=x, v=v, target_lane=target, start_lane=start_lane,
                       tv_yields=None if yields is None else np.array(yields, dtype=bool),
                       passer=passer)


def test_gap_rule_in_a_stream():
    """Hand-worked: TV 0 has gone by 12 m ahead (bumper gap 7 m), TV 1 follows behind the AV."""
    s = _stream([
        (0, 25, 2, [(12, 25), (-20, 25)]),  # behind TV 0, in front of TV 1 (gap 15, as fast): LANE_LEFT
        (0, 25, 2, [(12, 25), (-20, 30)]),  # TV 1 dv 5: 25 / 22 = 1.14 <= 3: LANE_LEFT
        (0, 25, 2, [(12, 25), (-20, 35)]),  # TV 1 dv 10: 100 / 22 = 4.5 > 3: too fast, IDLE
        (0, 25, 2, [(12, 25), (-8, 25)]),  # TV 1 bumper gap 3 m < 4 m: too close, IDLE
        (0, 25, 2, [(12, 20), (-20, 25)]),  # TV 0 ahead but slower: no room behind it, IDLE
        (0, 25, 1, [(12, 25), (-20, 25)]),  # changing, TV 1 behind, 25 < 29.5: FASTER
        (0, 25, 1, [(30, 25), (12, 25)]),  # changing, every TV ahead: IDLE
    ])
    np.testing.assert_array_equal(merge_actions(s), [LANE_LEFT, LANE_LEFT, IDLE, IDLE, IDLE,
                                                      FASTER, IDLE])
    three = _stream([(0, 25, 2, [(30, 25), (12, 25), (-20, 25)]),  # a gap between TV 1 and 2
                     (0, 25, 2, [(30, 25), (-8, 25), (-40, 25)])])  # TV 1 too close (gap 3)
    np.testing.assert_array_equal(merge_actions(three), [LANE_LEFT, IDLE])
    # cautious: TV 1 must be MERGE_GAP + 1.5 s * 25 = 41.5 m (bumper) behind and not faster
    c = _stream([(0, 25, 2, [(12, 25), (-20, 25)]), (0, 25, 2, [(12, 25), (-46.5, 25)]),
                 (0, 25, 2, [(12, 25), (-46.4, 25)])])
    np.testing.assert_array_equal(cautious_actions(c), [IDLE, LANE_LEFT, IDLE])


def test_oracle_in_a_stream_trusts_only_the_yielders():
    """TV 0 gone by; TV 1 20 m behind and 5 m/s faster (fine if it yields; a passer closes
    12.5 m > the slack of 11 m); TV 2 60 m behind, as fast (gap 55 >= 41.5: safe either way)."""
    row = (0, 25, 2, [(12, 25), (-20, 30), (-60, 25)])
    s = lambda yields: _stream([row], yields=[yields])  # noqa: E731
    assert oracle_actions(s([False, True, False]))[0] == LANE_LEFT  # TV 1 yields: it will brake
    assert oracle_actions(s([True, False, True]))[0] == IDLE  # TV 1 passes: refused
    assert oracle_actions(s([False, False, False]))[0] == IDLE
    assert merge_actions(s(None))[0] == LANE_LEFT and cautious_actions(s(None))[0] == IDLE


def test_both_backends_give_the_policies_every_tvs_intention():
    from socialdrive.sim.batch.policies import policy_state as batch_state
    from socialdrive.sim.highway.arrays import policy_state

    env = make_env(tv_count=3)
    env.reset(seed=0)
    base = env.unwrapped
    state = policy_state(env)
    assert state.x.shape == (1, 5) and len(base.tvs) == 3 and base.tv is base.tvs[0]
    np.testing.assert_array_equal(state.tv_yields, [[i == "yielding" for i in base.tv_intentions]])
    sim = BatchSimulator(2, {"tv_count": 3})
    sim.intentions[:] = [["yielding", "passing", "passing"], ["passing", "passing", "yielding"]]
    np.testing.assert_array_equal(batch_state(sim).tv_yields, [[True, False, False],
                                                              [False, False, True]])
    assert list(sim.intention) == ["yielding", "passing"]  # TV 0's


def test_only_the_gaps_two_boundaries_matter_in_a_stream():
    """Hand-worked: the follower (nearest TV at or behind the AV) and the leader (nearest TV
    ahead) bound the gap; a faster TV behind the follower, or a slower TV ahead of the leader,
    does not close it."""
    rows = [
        (0, 25, 2, [(-50, 25), (-100, 30)]),  # follower TV 0: bumper gap 45 >= 41.5, as fast: safe
        (0, 25, 2, [(12, 25), (60, 20)]),  # leader TV 0 gone by (gap 7, as fast); TV 1 slower, ahead
        (0, 25, 2, [(-100, 30), (-50, 25)]),  # the same as row 0 with the columns swapped
        (0, 25, 2, [(-50, 30), (-100, 25)]),  # follower 5 m/s faster: not safe; trusted: ok
    ]
    s = _stream(rows, yields=[[False, False], [False, False], [False, False], [True, False]])
    np.testing.assert_array_equal(cautious_actions(s), [LANE_LEFT, LANE_LEFT, LANE_LEFT, IDLE])
    np.testing.assert_array_equal(oracle_actions(s), [LANE_LEFT, LANE_LEFT, LANE_LEFT, LANE_LEFT])
    # trust only counts toward the follower: a yielding TV far behind does not make room
    far = _stream([(0, 25, 2, [(-20, 35), (-60, 25)])], yields=[[False, True]])
    assert oracle_actions(far)[0] == IDLE
    assert oracle_actions(_stream([(0, 25, 2, [(-20, 30), (-60, 25)])], yields=[[True, False]]))[0] \
        == LANE_LEFT


def test_the_passer_model_comes_from_the_config_on_both_backends():
    from socialdrive.sim.batch.policies import policy_state as batch_state
    from socialdrive.sim.highway.arrays import policy_state

    assert passer_model({"tv_passer_max_decel": None, "tv_reaction_time": [0.3, 0.8]}) == \
        PasserModel(6.0, LANE_CROSSING_TIME)  # IDM's ACC_MAX, no delayed leader
    config = {"tv_passer_max_decel": 2.5, "tv_reaction_time": [0.5, 1.5],
              "tv_passer_delayed_leader": True}
    assert passer_model(config) == PasserModel(2.5, LANE_CROSSING_TIME + 1.5)
    assert passer_model({**config, "tv_reaction_time": 0.7}).delay == LANE_CROSSING_TIME + 0.7
    assert passer_model({**config, "tv_max_decel": 2.0}).decel == 2.0  # the smaller bound
    assert passer_model({**config, "tv_max_decel": 3.25}).decel == 2.5
    assert passer_model({"tv_max_decel": 3.25, "tv_reaction_time": 0.5}).decel == 3.25
    env = make_env(**config)
    env.reset(seed=0)
    assert policy_state(env).passer == PasserModel(2.5, 2.0)
    assert batch_state(BatchSimulator(2, config)).passer == PasserModel(2.5, 2.0)


def test_post_merge_brake_by_hand():
    """Changing lanes (target lane 1), the FV rule toward the nearest TV ahead in the new lane:
    SLOWER within 10 m (bumper gap) or 3 s (time to collision); `merge` (no brake) holds."""
    rows = [
        (0, 100, 8, 25, 25, 25, 1),  # TV 8 m ahead: bumper gap 3 m < 10: SLOWER (merge: IDLE)
        (0, 100, 30, 30, 25, 20, 1),  # gap 25 m, closing 10 m/s: ttc 2.5 s < 3: SLOWER
        (0, 100, 30, 25, 25, 20, 1),  # gap 25 m, closing 5 m/s: ttc 5 s: hold, none behind: IDLE
        (0, 100, 16, 25, 25, 40, 1),  # gap 11 m, opening: IDLE
        (0, 100, -20, 25, 25, 30, 1),  # TV behind: the hold's FASTER, no brake
        (0, 100, 8, 25, 25, 25, 2),  # not changing, TV 8 m ahead (gap 3): the wait, IDLE
    ]
    s = _state(rows, yields=[True] * 6)
    braked = [SLOWER, SLOWER, IDLE, IDLE, FASTER]
    for kernel in (trusting_actions, cautious_actions, wary_actions, oracle_actions):
        np.testing.assert_array_equal(kernel(s)[:5], braked, err_msg=kernel.__name__)
    np.testing.assert_array_equal(merge_actions(s)[:5], [IDLE, IDLE, IDLE, IDLE, FASTER])
    assert cautious_actions(s)[5] == IDLE and merge_actions(s)[5] == IDLE


def test_post_merge_brake_reads_the_nearest_tv_ahead_in_the_new_lane():
    """Two TVs ahead: the nearest (20 m, opening) decides, not the farther one (40 m ahead at
    10 m/s: gap 35 m closing 20 m/s, ttc 1.75 s, which would brake); a TV ahead in another lane
    does not count."""
    s = _stream([(0, 30, 1, [(40, 10), (20, 35)])])
    assert trusting_actions(s)[0] == IDLE
    near_slow = _stream([(0, 30, 1, [(20, 35), (40, 10)]), (0, 30, 1, [(40, 10), (300, 35)])])
    np.testing.assert_array_equal(trusting_actions(near_slow), [IDLE, SLOWER])
    other_lane = _stream([(0, 30, 1, [(40, 10), (300, 35)])])
    object.__setattr__(other_lane, "target_lane", other_lane.target_lane.copy())
    other_lane.target_lane[0, 2] = 0  # TV 0 heads for lane 0: not in the AV's new lane
    assert trusting_actions(other_lane)[0] == IDLE


def test_post_merge_brake_reads_the_fv_when_it_changed_lanes_too():
    """The FV, 20 m ahead at 10 m/s (gap 15 m, closing 20 m/s: ttc 0.75 s), steering to the
    AV's new lane (as MOBIL lets it at a lane end) is the vehicle ahead: SLOWER; the same FV
    staying in the start lane does not count (the TV 300 m ahead is far: IDLE)."""
    s = _stream([(0, 30, 1, [(300, 35)]), (0, 30, 1, [(300, 35)])])
    object.__setattr__(s, "x", s.x.copy())
    object.__setattr__(s, "v", s.v.copy())
    object.__setattr__(s, "target_lane", s.target_lane.copy())
    s.x[:, 1], s.v[:, 1] = 20.0, 10.0
    s.target_lane[0, 1] = 1  # env 0: the FV heads for lane 1 too
    for kernel in (trusting_actions, cautious_actions, wary_actions):
        np.testing.assert_array_equal(kernel(s), [SLOWER, IDLE], err_msg=kernel.__name__)


def test_the_gap_rules_wait_before_the_lane_end_by_hand():
    """Waiting in the start lane with the lane end's obstacle at x = 100 (rear face 99 m): the
    FV rule toward it, a stopped leader. AV front at x + 2.5: gap 99 - (x + 2.5); the TV
    beside the AV (no gap: the rules wait)."""
    rows = [
        (0, 300, 0, 20, 25, 20, 2),  # gap 96.5 m at 20 m/s: ttc 4.8 s: IDLE
        (40, 300, 40, 20, 25, 20, 2),  # gap 56.5 m at 20 m/s: ttc 2.8 s < 3: SLOWER
        (88, 300, 88, 0.5, 25, 0.5, 2),  # gap 8.5 m < 10 (creeping): SLOWER
        (80, 300, 80, 4, 25, 4, 2),  # gap 16.5 m at 4 m/s: ttc 4.1 s: IDLE
    ]
    s = _state(rows)
    with_end = PolicyState(x=s.x, v=s.v, target_lane=s.target_lane, start_lane=2,
                           passer=PASSER, lane_end=100.0)
    expected = [IDLE, SLOWER, SLOWER, IDLE]
    for kernel in (keep_actions, cautious_actions, wary_actions):
        np.testing.assert_array_equal(kernel(with_end), expected, err_msg=kernel.__name__)
        np.testing.assert_array_equal(kernel(s), [IDLE] * 4, err_msg=kernel.__name__)
