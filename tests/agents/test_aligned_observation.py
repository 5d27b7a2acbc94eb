"""Intention inputs aligned with the Kinematics rows (`aligned=True`): each row's flag and value
belong to the vehicle that row shows. The reference is not `obs_rows`: a row's vehicle is found
from the observation itself (its relative x, denormalised) against the TVs' true positions."""

from __future__ import annotations

import numpy as np
import pytest

import socialdrive
from socialdrive.agents.observations import (
    BeliefObservation,
    IntentionObservation,
    OracleObservation,
)
from socialdrive.intent import load_default_model
from socialdrive.sim.config import make_config
from socialdrive.sim.constants import MAX_SPEED
from socialdrive.sim.observation import KinematicsObserver

X_LOW, X_HIGH = -5.0 * MAX_SPEED, 5.0 * MAX_SPEED  # the observation's x range (normalised)


def test_the_rows_are_the_vehicles_nearest_first_by_hand():
    obs_config = {"features": ["x", "y", "vx", "vy"], "vehicles_count": 5, "see_behind": True}
    observer = KinematicsObserver(obs_config, lanes_count=2)
    # AV, FV 30 m ahead in its lane, TV 0 10 m behind in the next lane, TV 1 50 m ahead there,
    # TV 2 500 m away (beyond perception)
    x = np.array([[100.0, 130.0, 90.0, 150.0, 600.0]])
    y = np.array([[4.0, 4.0, 0.0, 0.0, 0.0]])
    ones, zeros = np.ones_like(x), np.zeros_like(x)
    _, rows = observer.observe_rows(x, y, ones, zeros, 20.0 * ones)
    assert rows.tolist() == [[0, 2, 1, 3, -1]]


def _row_tv(rel_x: float, av_x: float, tv_x: np.ndarray) -> int | None:
    """The TV whose true x the row's relative x (denormalised) puts it at; None if none."""
    hit = np.flatnonzero(np.abs(tv_x - (av_x + rel_x)) < 0.05)
    return int(hit[0]) if hit.size == 1 else None


def _check(obs, base, values, av_x, tv_x, count):
    """Every env and row: flag 1 and the TV's value on a TV's row, 0 and 0 elsewhere."""
    n = obs.shape[0]
    kin = obs[:, :base].reshape(n, count, 4)
    extra = obs[:, base:].reshape(n, count, 2)
    checked = 0
    for i in range(n):
        for r in range(1, count):
            norm = float(kin[i, r, 0])
            if not np.any(kin[i, r]) or abs(norm) >= 1.0:  # empty, or clipped: no position
                assert extra[i, r, 0] in (0.0, 1.0)
                continue
            rel = X_LOW + (norm + 1.0) / 2.0 * (X_HIGH - X_LOW)
            j = _row_tv(rel, av_x[i], tv_x[i])
            if j is None:  # the FV
                assert extra[i, r].tolist() == [0.0, 0.0]
            else:
                assert extra[i, r, 0] == 1.0
                assert extra[i, r, 1] == pytest.approx(values[i, j], abs=1e-6)
                checked += 1
        assert extra[i, 0].tolist() == [0.0, 0.0]  # row 0: the AV
    return checked


def _flags(info, envs):
    """The true intentions (1 yielding) of the TVs of `envs`, from info["tv_intentions"]."""
    return np.array([[1.0 if lab == "yielding" else 0.0 for lab in str(info["tv_intentions"][i])
                      .split(",")] for i in envs])


@pytest.mark.parametrize("backend,n,steps", [("batch", 6, 40), ("highway", 2, 12)])
def test_aligned_inputs_follow_the_rows_on_both_backends(backend, n, steps):
    config = {"preset": "dense"}
    k = make_config(config)["tv_count"]
    model = load_default_model("sim")
    env = socialdrive.make_vec(n, backend=backend, config=config, seed=3)
    aligned = IntentionObservation(env, model, aligned=True)
    oracle = OracleObservation(socialdrive.make_vec(n, backend=backend, config=config, seed=3),
                               aligned=True)
    plain = IntentionObservation(socialdrive.make_vec(n, backend=backend, config=config, seed=3),
                                 model)
    # the belief filter's P(yield), aligned, against the same filter in the TVs' order
    belief = BeliefObservation(socialdrive.make_vec(n, backend=backend, config=config, seed=3),
                               aligned=True)
    b_plain = BeliefObservation(socialdrive.make_vec(n, backend=backend, config=config, seed=3))
    count = env.single_observation_space.shape[0]
    base = count * 4
    assert aligned.single_observation_space.shape == (base + 2 * count,)
    obs, info = aligned.reset(seed=3)
    o_obs, _ = oracle.reset(seed=3)
    p_obs, _ = plain.reset(seed=3)
    b_obs, _ = belief.reset(seed=3)
    bp_obs, _ = b_plain.reset(seed=3)
    assert belief.single_observation_space.shape == (base + 2 * count,)
    rng = np.random.default_rng(0)
    checked = finals = 0
    for _ in range(steps):
        inter = info["interaction"]
        av_x = np.asarray(inter["av_x"], dtype=float).reshape(n)
        tv_x = np.stack([np.asarray(v, dtype=float) for v in inter["tv_x"]]).reshape(n, k)
        checked += _check(obs, base, p_obs[:, base:], av_x, tv_x, count)  # P(yield) of TV j
        checked += _check(o_obs, base, _flags(info, range(n)), av_x, tv_x, count)
        checked += _check(b_obs, base, bp_obs[:, base:], av_x, tv_x, count)
        actions = rng.integers(0, 5, size=n)
        obs, _, term, trunc, info = aligned.step(actions)
        o_obs, _, _, _, o_info = oracle.step(actions)
        p_obs, _, _, _, p_info = plain.step(actions)
        b_obs, _, _, _, b_info = belief.step(actions)
        bp_obs, _, _, _, bp_info = b_plain.step(actions)
        done = np.flatnonzero(term | trunc)
        if done.size:  # the last observation of an episode, against its last info
            fin = info["final_info"]["interaction"]
            f_av = np.asarray(fin["av_x"], dtype=float).reshape(n)[done]
            f_tv = np.stack([np.asarray(fin["tv_x"][i], dtype=float) for i in done])
            last = np.stack([info["final_obs"][i] for i in done])
            p_last = np.stack([p_info["final_obs"][i] for i in done])[:, base:]
            finals += _check(last, base, p_last, f_av, f_tv, count)
            o_last = np.stack([o_info["final_obs"][i] for i in done])
            flags = _flags(o_info["final_info"], done)
            finals += _check(o_last, base, flags, f_av, f_tv, count)
            b_last = np.stack([b_info["final_obs"][i] for i in done])
            bp_last = np.stack([bp_info["final_obs"][i] for i in done])[:, base:]
            finals += _check(b_last, base, bp_last, f_av, f_tv, count)
    assert checked > 4 * n  # TVs were in view, rows were checked
    if backend == "batch":
        assert finals > 0  # episodes ended: their last observations were checked


def test_the_lane_end_row_is_not_a_tv_by_hand():
    """`OBSTACLE_ROW` (-2, the lane end) and empty rows (-1) get flag 0 and value 0, like the AV
    (0) and the FV (1); TV j's rows (2 + j) get TV j's value."""
    from socialdrive.agents.observations import align_to_rows
    from socialdrive.sim.observation import OBSTACLE_ROW

    shown = np.array([[0, OBSTACLE_ROW, 3, 1, 2, -1]])
    values = np.array([[0.25, 0.75]])
    assert align_to_rows(values, shown).tolist() == [[0, 0, 0, 0, 1, 0.75, 0, 0, 1, 0.25, 0, 0]]


@pytest.mark.parametrize("backend,n", [("batch", 4), ("highway", 2)])
def test_aligned_inputs_skip_the_lane_end_row(backend, n):
    """`us101`: the lane end's obstacle is a row of the observation (info obs_rows -2); the
    aligned oracle gives it flag 0 and value 0, and the TVs' rows their own intentions."""
    from socialdrive.sim.observation import OBSTACLE_ROW

    config = {"preset": "us101"}
    env = OracleObservation(socialdrive.make_vec(n, backend=backend, config=config, seed=5),
                            aligned=True)
    count = env.env.single_observation_space.shape[0]
    base = count * 4
    obs, info = env.reset(seed=5)
    seen = 0
    for _ in range(14):  # the AV starts 211 m short of the lane end, beyond perception (200 m)
        rows = np.stack([np.asarray(info["obs_rows"][i], dtype=np.int64) for i in range(n)])
        extra = obs[:, base:].reshape(n, count, 2)
        flags = _flags(info, range(n))
        for i, r in zip(*np.nonzero(rows == OBSTACLE_ROW), strict=True):
            assert extra[i, r].tolist() == [0.0, 0.0]
            seen += 1
        for i, r in zip(*np.nonzero(rows >= 2), strict=True):
            assert extra[i, r].tolist() == [1.0, flags[i, rows[i, r] - 2]]
        obs, _, term, trunc, info = env.step(np.ones(n, dtype=np.int64))  # IDLE
        assert not (term | trunc).any()
    assert seen > 0
