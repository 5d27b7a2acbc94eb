"""The look-ahead planners (`socialdrive.sim.batch.planner`) and the simulator's copies: the copy
leaves the original untouched bit for bit, a copy of the true state predicts the real simulator's
own future exactly, the batched rollout equals a plain per-env loop, the blind copies' hidden
draws, and the courtesy tracker against the frame log."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from scipy.stats import binomtest

from socialdrive.sim.actions import LANE_LEFT
from socialdrive.sim.batch.planner import LookAheadPlanner, PlannerSettings, rollout_collides
from socialdrive.sim.batch.policies import policy_state
from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.batch.simulator import BatchSimulator
from socialdrive.sim.batch.state import BatchState
from socialdrive.sim.config import PASSING, YIELDING
from socialdrive.sim.constants import AV
from socialdrive.sim.policies import hold_actions

#: a stream where merging at once collides in some episodes and not in others
STREAM = {"tv_count": 3, "tv_passer_max_decel": 2.0, "tv_passer_delayed_leader": True,
          "tv_reaction_time": [0.5, 1.5], "tv_gap": [5, 30], "tv_headway_median": 1.0,
          "av_x": 600}


def _sim(n, config=STREAM, seed=0, steps=0):
    sim = BatchSimulator(n, config)
    sim.reset(np.arange(n), sample_scenarios(sim.config, np.random.default_rng(seed), n))
    for _ in range(steps):  # a few steps of waiting: percept buffers and timers in use
        sim.step(np.full(n, 1))
    return sim


def _snapshot(sim):
    arrays = {f.name: getattr(sim.state, f.name).copy() for f in fields(BatchState)}
    arrays.update(intentions=sim.intentions.copy(), svos=sim.svos.copy(),
                  reactions=sim.reactions.copy(), brake=sim.tv_brake_max.copy())
    return arrays


def _same(a, b):
    """Bit for bit (object arrays by value)."""
    if a.dtype == object:
        return a.shape == b.shape and (a == b).all()
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _merge_then_hold(sim, steps):
    actions = np.full(sim.n, LANE_LEFT)
    for _ in range(steps):
        sim.step(actions)
        actions = hold_actions(policy_state(sim))


def test_copy_leaves_the_original_untouched_bit_for_bit():
    sim = _sim(6, steps=3)
    before = _snapshot(sim)
    copy = sim.copy([1, 4, 4], reps=3)
    after_copy = _snapshot(copy)
    for name, value in before.items():  # each copy is its row, exactly
        rows = np.repeat([1, 4, 4], 3)
        expected = np.arange(copy.n) if name == "rows" else value[rows]
        assert _same(after_copy[name], expected), name
    _merge_then_hold(copy, 8)
    copy.set_hidden(np.full((9, 3), YIELDING, dtype=object), np.zeros((9, 3)),
                    np.full((9, 3), 1.0), np.full((9, 3), 4.0), np.full(9, 4.0))
    copy.step(np.zeros(9, dtype=np.int64))
    for name, value in _snapshot(sim).items():
        assert _same(value, before[name]), name
    assert sim.tv_params.intention is sim.intentions  # the original's params still its arrays


def test_a_copy_of_the_true_state_predicts_the_real_future_exactly():
    """A copy stepped with the same actions is the real simulator, every array bit for bit at
    every step (what planner-exact's rollout relies on)."""
    real = _sim(40, steps=2)
    copy = real.copy()
    actions = np.full(real.n, LANE_LEFT)
    for _ in range(12):
        real.step(actions)
        copy.step(actions)
        a, b = _snapshot(real), _snapshot(copy)
        for name in a:
            assert _same(a[name], b[name]), name
        actions = hold_actions(policy_state(real))
        np.testing.assert_array_equal(actions, hold_actions(policy_state(copy)))


def test_planner_exact_predicts_the_collisions_the_real_simulator_then_has():
    n, steps = 300, 12
    real = _sim(n, steps=1)
    predicted = rollout_collides(real, np.arange(n), "planner-exact", PlannerSettings(horizon=6.0),
                                 np.random.default_rng(0))
    crashed = np.zeros(n, dtype=bool)
    ended = np.zeros(n, dtype=bool)
    actions = np.full(n, LANE_LEFT)
    for _ in range(steps):  # the real simulator, merging now and holding
        real.step(actions)
        crashed |= real.state.crashed[:, AV] & ~ended
        ended |= real.terminated() | real.truncated()
        actions = hold_actions(policy_state(real))
    assert 0 < crashed.sum() < n  # both outcomes occur
    np.testing.assert_array_equal(predicted, crashed)


def test_batched_rollout_equals_a_per_env_loop():
    sim = _sim(12, steps=1)
    s = PlannerSettings(copies=4, horizon=3.0)
    batched = rollout_collides(sim, np.arange(12), "planner-exact", s, np.random.default_rng(0))
    loop = [rollout_collides(sim, np.array([i]), "planner-exact", s, np.random.default_rng(0))[0]
            for i in range(12)]
    np.testing.assert_array_equal(batched, loop)
    # blind: the same uniforms per env (one generator draw for the batch = per-env rows of it)
    rng = np.random.default_rng(5)
    blind = rollout_collides(sim, np.arange(12), "planner-blind", s, rng)
    assert blind.dtype == bool and blind.shape == (12,)


def _hidden_of_copies(kind, copies, n=50):
    sim = _sim(n, steps=1)
    seen = {}
    real_copy = BatchSimulator.copy

    def spy(self, rows=None, reps=1):
        out = real_copy(self, rows, reps)
        seen["copy"] = out
        return out

    BatchSimulator.copy = spy
    try:
        rollout_collides(sim, np.arange(n), kind, PlannerSettings(copies=copies, horizon=0.5),
                         np.random.default_rng(1))
    finally:
        BatchSimulator.copy = real_copy
    return sim, seen["copy"]


def test_blind_copies_redraw_the_hidden_values_with_the_corner_cases():
    copies = 16
    sim, c = _hidden_of_copies("planner-blind", copies)
    m = np.arange(c.n) % copies
    assert (c.intentions[m == 0] == PASSING).all() and (c.intentions[m == 1] == YIELDING).all()
    rest = c.intentions[m >= 2] == YIELDING
    p = sim.config["p_yield"]
    assert binomtest(int(rest.sum()), rest.size, p).pvalue > 0.001
    low, high = sim.config["tv_reaction_time"]
    assert ((c.reactions >= low) & (c.reactions <= high)).all()
    assert np.unique(c.reactions).size > c.n  # redrawn per TV and copy
    assert not np.array_equal(c.svos, np.repeat(sim.svos, copies, axis=0))
    np.testing.assert_array_equal(c.state.delay_frames, np.round(c.reactions * 10).astype(int))


def test_informed_copies_keep_the_true_intentions():
    copies = 8
    sim, c = _hidden_of_copies("planner-informed", copies)
    truth = np.repeat(sim.intentions, copies, axis=0)
    # the rollout of 0.5 s ran after set_hidden; intentions are not changed by stepping
    assert (c.intentions == truth).all()
    assert not np.array_equal(c.reactions, np.repeat(sim.reactions, copies, axis=0))
    yielders = c.svos[truth == YIELDING]
    passers = c.svos[truth == PASSING]
    assert yielders.mean() > passers.mean()  # each from its true class


def test_the_planner_merges_only_where_no_copy_collides():
    sim = _sim(60, steps=1)
    planner = LookAheadPlanner("planner-exact")
    actions = planner.act(sim)
    collides = rollout_collides(sim, np.arange(60), "planner-exact", PlannerSettings(),
                                np.random.default_rng(0))
    np.testing.assert_array_equal(actions == LANE_LEFT, ~collides)


def test_courtesy_tracker_against_the_frame_log():
    """tv_brake_max = the strongest braking of any TV at the frames from the AV's lane-change
    decision on, tv_brake_loss = the sum over those frames and the TVs of the braking times
    the frame's 0.1 s, read from every frame's recorded accelerations."""
    sim = _sim(30, steps=0)
    sim.record = True
    expected = np.zeros(30)
    loss = np.zeros(30)
    rng = np.random.default_rng(3)
    for step in range(14):
        actions = np.where(rng.random(30) < 0.3, LANE_LEFT, 1) if step < 4 else np.ones(30, int)
        sim.step(actions)
        for rec in sim.frame_records:
            committed = sim.state.target_lane[:, AV] != sim.start_lane  # set at the step's frame 0
            braking = np.maximum(-rec["acc"][:, 2:], 0.0)
            expected = np.where(committed, np.maximum(expected, braking.max(axis=1)), expected)
            loss = loss + np.where(committed, braking.sum(axis=1) * 0.1, 0.0)
    intact = ~sim.state.crashed[:, 2:].any(axis=1)  # a crashed TV's frames are left out
    assert (expected[intact] > 0).any() and (~intact).any()
    np.testing.assert_array_equal(sim.tv_brake_max[intact], expected[intact])
    np.testing.assert_array_equal(sim.tv_brake_loss[intact], loss[intact])
    assert (sim.tv_brake_max <= expected).all() and (sim.tv_brake_loss <= loss).all()
    assert (loss[intact] > expected[intact] * 0.1).any()  # a sum of several frames' braking
    expected, loss = sim.tv_brake_max.copy(), sim.tv_brake_loss.copy()
    sim.reset(np.array([0, 1]), {k: v[:2] for k, v in sample_scenarios(
        sim.config, np.random.default_rng(9), 2).items()})
    np.testing.assert_array_equal(sim.ended_tv_brake_max[:2], expected[:2])
    np.testing.assert_array_equal(sim.ended_tv_brake_loss[:2], loss[:2])
    assert (sim.tv_brake_max[:2] == 0).all() and (sim.tv_brake_loss[:2] == 0).all()


def test_the_episode_runner_keeps_each_first_episodes_courtesy():
    """`iter_batch_episodes`' tv_brake_max against the bare simulator stepped by hand with the
    same scenarios and policy, read at the step each env's episode ends (no autoreset)."""
    from socialdrive.sim.batch.episodes import iter_batch_episodes
    from socialdrive.sim.batch.policies import make_batch_policy

    n = 40
    [part] = list(iter_batch_episodes("wary", n, STREAM, seed=2))
    sim = BatchSimulator(n, STREAM)
    sim.reset(np.arange(n), sample_scenarios(sim.config, np.random.default_rng(2), n))
    policy = make_batch_policy("wary")
    expected, loss = np.full(n, np.nan), np.full(n, np.nan)
    while np.isnan(expected).any():
        sim.step(policy(sim))
        ended = (sim.terminated() | sim.truncated()) & np.isnan(expected)
        expected[ended] = sim.tv_brake_max[ended]
        loss[ended] = sim.tv_brake_loss[ended]
    assert (expected > 0).any()
    np.testing.assert_array_equal(part.tv_brake_max, expected)
    np.testing.assert_array_equal(part.tv_brake_loss, loss)
