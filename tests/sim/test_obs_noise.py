"""Observation noise (`socialdrive.sim.noise`, keys obs_noise_position and
obs_noise_speed) on both backends: zero is a no-op, the noise has the requested standard
deviation, the AV's row and the episodes are untouched, and both backends draw the same noise."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from scipy import stats

import socialdrive  # noqa: F401
from socialdrive.sim.batch.from_highway import scenarios_of
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.config import make_config
from socialdrive.sim.constants import AV, ENV_ID, FV, TV
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.noise import OBS_NOISE_SALT, ObservationNoise, noise_generator

#: Absolute, unnormalised kinematics: the observation is the noisy state itself.
RAW = {"features": ["presence", "x", "y", "vx", "vy"], "vehicles_count": 3,
       "see_behind": True, "normalize": False, "absolute": True, "clip": False}
POS, SPD = 1.5, 0.8
NOISY = {"observation": RAW, "obs_noise_position": POS, "obs_noise_speed": SPD}
X, Y, VX, VY = 1, 2, 3, 4  # feature columns of RAW


def test_kernel_on_hand_arrays():
    x = np.array([[0.0, 50.0, -10.0], [5.0, 45.0, -20.0]])
    y = np.array([[8.0, 8.0, 4.0], [8.0, 8.0, 4.0]])
    h = np.array([[0.1, 0.0, 0.05], [0.0, -0.02, 0.0]])
    v = np.array([[30.0, 25.0, 40.0], [29.0, 0.0, 38.0]])
    noise = ObservationNoise(POS, SPD, n=3)
    noise.seed(7)
    rows = np.array([2, 0])
    xo, yo, co, so, vo = noise.apply(x, y, np.cos(h), np.sin(h), v, rows=rows)
    for k, r in enumerate(rows):  # env r's generator is [7 + r, salt]; rows x, y, vx, vy
        z = np.random.default_rng([7 + r, OBS_NOISE_SALT]).standard_normal((4, 2))
        np.testing.assert_allclose(xo[k, 1:], x[k, 1:] + POS * z[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(yo[k, 1:], y[k, 1:] + POS * z[1], rtol=0, atol=1e-12)
        np.testing.assert_allclose((vo * co)[k, 1:], (v * np.cos(h))[k, 1:] + SPD * z[2],
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose((vo * so)[k, 1:], (v * np.sin(h))[k, 1:] + SPD * z[3],
                                   rtol=0, atol=1e-12)
    for out, inp in ((xo, x), (yo, y), (co, np.cos(h)), (so, np.sin(h)), (vo, v)):
        np.testing.assert_array_equal(out[:, AV], inp[:, AV])  # the AV knows itself
    assert noise_generator(None) is not noise_generator(None)


def test_zero_noise_is_a_no_op():
    noise = ObservationNoise(0.0, 0.0, n=4)
    noise.seed(3)
    assert not noise.active and noise.rngs == [None] * 4  # no generator, no draw
    arrays = tuple(np.ones((4, 3)) for _ in range(5))
    assert all(a is b for a, b in zip(noise.apply(*arrays), arrays, strict=True))
    cfg = {"observation": RAW}
    zero = {**cfg, "obs_noise_position": 0.0, "obs_noise_speed": 0.0}
    a, b = BatchVectorEnv(64, cfg, seed=5), BatchVectorEnv(64, zero, seed=5)
    oa, ob = a.reset()[0], b.reset()[0]
    act = make_batch_policy("merge")
    for _ in range(10):
        np.testing.assert_array_equal(oa, ob)
        oa, ob = a.step(act(a.sim))[0], b.step(act(b.sim))[0]
    ea, eb = gym.make(ENV_ID, config=cfg), gym.make(ENV_ID, config=zero)
    np.testing.assert_array_equal(ea.reset(seed=4)[0], eb.reset(seed=4)[0])


def test_config_keys_bounds():
    c = make_config({})
    assert c["obs_noise_position"] == 0.0 and c["obs_noise_speed"] == 0.0
    for key in ("obs_noise_position", "obs_noise_speed"):
        for bad in (-0.1, 10.5):
            with pytest.raises(ValueError, match=rf"'{key}' = .* out of range; allowed \[0, 10\]"):
                make_config({key: bad})
    with pytest.raises(ValueError, match="need 'observation.type' = 'FastKinematics'"):
        make_config({"obs_noise_speed": 1.0, "observation": {"type": "Kinematics"}})


def _residuals_pass(r: np.ndarray, sigma: float) -> None:
    """Chi-square on the variance (two-sided, 0.1 %) and KS against N(0, sigma)."""
    n = r.size
    chi2 = float((r**2).sum() / sigma**2)
    assert stats.chi2.ppf(0.0005, n) < chi2 < stats.chi2.ppf(0.9995, n), (chi2, n)
    assert stats.kstest(r / sigma, "norm").pvalue > 1e-3


def test_batch_noise_has_the_requested_std():
    env = BatchVectorEnv(3000, NOISY, seed=0)
    obs = env.reset()[0]
    s = env.sim.state
    # nearest first: the TV (5-25 m behind) before the FV (40-60 m ahead)
    truth = {TV: 1, FV: 2}
    for k, row in truth.items():
        _residuals_pass(obs[:, row, X] - s.x[:, k], POS)
        _residuals_pass(obs[:, row, Y] - s.y[:, k], POS)
        _residuals_pass(obs[:, row, VX] - s.v[:, k] * s.cos_h[:, k], SPD)
        _residuals_pass(obs[:, row, VY] - s.v[:, k] * s.sin_h[:, k], SPD)
    np.testing.assert_allclose(obs[:, 0, X], s.x[:, AV].astype(np.float32), rtol=0, atol=0)
    # relative (the default observation's convention): the noise of the relative x
    rel = BatchVectorEnv(3000, {**NOISY, "observation": {**RAW, "absolute": False}}, seed=0)
    o = rel.reset()[0]
    _residuals_pass(o[:, 1, X] - (rel.sim.state.x[:, TV] - rel.sim.state.x[:, AV]), POS)
    wrong = BatchVectorEnv(3000, {**NOISY, "obs_noise_position": 1.2 * POS}, seed=0)
    w = wrong.reset()[0]
    with pytest.raises(AssertionError):  # the test tells a 20 % wrong sigma
        _residuals_pass(w[:, 1, X] - wrong.sim.state.x[:, TV], POS)


def test_highway_noise_has_the_requested_std():
    env = gym.make(ENV_ID, config=NOISY)
    base = env.unwrapped
    res: dict[str, list[float]] = {"x": [], "y": [], "vx": [], "vy": []}
    av_rows = []
    for seed in range(400):
        obs, _ = env.reset(seed=seed)
        tv = base.tv
        res["x"].append(obs[1, X] - tv.position[0])
        res["y"].append(obs[1, Y] - tv.position[1])
        res["vx"].append(obs[1, VX] - tv.speed * np.cos(tv.heading))
        res["vy"].append(obs[1, VY] - tv.speed * np.sin(tv.heading))
        av = base.vehicle
        av_rows.append(obs[0, X:VX] - np.float32(av.position))
    for key, sigma in (("x", POS), ("y", POS), ("vx", SPD), ("vy", SPD)):
        _residuals_pass(np.asarray(res[key], dtype=float), sigma)
    assert np.abs(np.array(av_rows)).max() < 1e-4  # float32 of the true AV position


def test_av_row_and_episodes_unchanged_by_noise():
    """Under a scripted policy (it reads the true state) the episodes are the same frame by frame
    and the AV's row of the observation is the noise-free one; the scenario draws are the same
    across episodes that follow without a seed."""
    clean_cfg = {"observation": RAW}
    a, b = BatchVectorEnv(200, clean_cfg, seed=1), BatchVectorEnv(200, NOISY, seed=1)
    oa, ob = a.reset()[0], b.reset()[0]
    act = make_batch_policy("merge")
    differs = False
    for _ in range(40):  # 20 s: every env ends its first episode and autoresets
        np.testing.assert_array_equal(oa[:, 0], ob[:, 0])
        differs |= not np.array_equal(oa[:, 1:], ob[:, 1:])
        for field in ("x", "y", "v", "h"):
            np.testing.assert_array_equal(getattr(a.sim.state, field), getattr(b.sim.state, field))
        oa, ob = a.step(act(a.sim))[0], b.step(act(b.sim))[0]
    assert differs
    for seed in (0, 3):
        logs = []
        for cfg in (clean_cfg, NOISY):
            env = gym.make(ENV_ID, config=cfg)
            policy = make_policy("merge", seed=seed)
            frames, scen = [], []
            for episode in range(2):  # the second without a seed
                obs, _ = env.reset(seed=seed if episode == 0 else None)
                scen.append(dict(env.unwrapped.scenario))
                done = False
                while not done:
                    obs, _, term, trunc, _ = env.step(policy(env.unwrapped, obs))
                    done = term or trunc
                frames.append(pd.DataFrame(env.unwrapped.frame_log()))
            logs.append((frames, scen))
        (fa, sa), (fb, sb) = logs
        assert sa == sb
        for x, y in zip(fa, fb, strict=True):
            pd.testing.assert_frame_equal(x, y)


def test_both_backends_draw_the_same_noise():
    """Env i of a batch vector env reset with seed s draws the noise of a highway-env episode
    reset with seed s + i: the same observations, step after step."""
    n, s = 12, 20
    envs = [gym.make(ENV_ID, config=NOISY).unwrapped for _ in range(n)]
    obs_h = [e.reset(seed=s + i)[0] for i, e in enumerate(envs)]
    vec = BatchVectorEnv(n, NOISY)
    obs_b = vec.reset(seed=s, options={"scenarios": scenarios_of(envs)})[0]
    policies = [make_policy("merge", seed=s + i) for i in range(n)]
    live = np.ones(n, dtype=bool)
    steps = 0
    while live.any() and steps < 12:
        for i in np.flatnonzero(live):
            np.testing.assert_allclose(obs_b[i], obs_h[i], rtol=0, atol=1e-4)
        actions = np.array([policies[i](e) if live[i] else 1 for i, e in enumerate(envs)])
        results = [e.step(int(a)) if live[i] else None
                   for i, (e, a) in enumerate(zip(envs, actions, strict=True))]
        obs_b = vec.step(actions)[0]
        for i in np.flatnonzero(live):
            obs_h[i] = results[i][0]
            live[i] = not (results[i][2] or results[i][3])
        steps += 1
