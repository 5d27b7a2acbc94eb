"""DQN-YI-belief's observation (`BeliefObservation`): the Kinematics observation and the belief
filter's P(yield) of each TV. The reference values are worked here from the svo model's
formulas (the paper's eq. (1) and IDM), not from `socialdrive.sim.belief`."""

from __future__ import annotations

import math

import numpy as np
import pytest

import socialdrive
from socialdrive.agents.methods import ObservationKind, get_method
from socialdrive.agents.observations import BeliefObservation
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.train import TrainSettings, train
from socialdrive.sim.belief import BeliefSettings
from tests.envs import FAST_ENV

SIGMA, BOUND = 0.5, 6.0
#: the paper world, the TV's reaction time fixed at 0.4 s (its percept one policy step old)
CONFIG = {"tv_reaction_time": 0.4, "duration": 6}


def _svo_prediction(phi_deg, v, v0, need, dx, dv):
    """The svo model by hand for a TV without a leader (IDM exponent 4, the midpoint of
    highway-env's range): IDM's free-road term 3 (1 - (v / v0)^4), the gap-opening
    acceleration 2 (dx - 5 - 10 + 2 dv) / 2^2 (bounded at -6), their compromise weighted by
    cos(phi) and 2 sin(phi), clipped to +-6."""
    a_self = 3.0 * (1.0 - (max(v, 0.0) / v0) ** 4.0)
    a_gap = max(2.0 * (dx - 5.0 - 10.0 + 2.0 * dv) / 4.0, -6.0)
    need = need if dx >= -15.0 else 0.0
    a_other = need * min(a_gap, a_self) + (1.0 - need) * a_self
    c, s = math.cos(math.radians(phi_deg)), 2.0 * math.sin(math.radians(phi_deg))
    return min(max((c * a_self + s * a_other) / (c + s), -6.0), 6.0)


def _need(st, i):
    """The merge pressure by hand: 1 when the AV signals toward lane 1 (offset or lateral speed
    0.25 toward it) or is stuck (a leader within 3 s, no faster than it + 1 m/s)."""
    toward = -1.0  # lane 1 is left of the AV's lane 2: y decreasing
    offset = (st["av_y"][i] - 4.0 * st["av_lane"][i]) * toward
    signal = offset >= 0.25 or st["av_vy"][i] * toward >= 0.25
    stuck = (st["av_has_leader"][i] > 0.5
             and st["av_leader_gap"][i] / max(st["av_v"][i], 1.0) < 3.0
             and st["av_leader_v"][i] <= st["av_v"][i] + 1.0)
    return 1.0 if signal else (1.0 if stuck else 0.0)


def test_the_observation_carries_the_hand_worked_belief():
    n = 4
    env = BeliefObservation(socialdrive.make_vec(n, backend="batch", config=CONFIG, seed=7),
                            settings=BeliefSettings(sigma=SIGMA, bound=BOUND, draws=1))
    obs, info = env.reset()
    prior = math.log((16 / 36) / (20 / 36))
    assert obs.shape == (n, env.base_dim + 1)
    np.testing.assert_allclose(obs[:, -1], 16 / 36, rtol=1e-6)
    log_odds = np.full(n, prior)
    prev = {k: np.asarray(v, dtype=float).copy() for k, v in info["interaction"].items()}
    valid = np.ones(n, dtype=bool)  # the hand model holds: the TV has no leader, one episode
    checked = 0
    for _ in range(10):
        obs, _, term, trunc, info = env.step(np.full(n, 1))  # IDLE: the AV stays behind the FV
        st = {k: np.asarray(v, dtype=float) for k, v in info["interaction"].items()}
        valid &= ~(term | trunc) & (st["tv_has_leader"] < 0.5) & (st["av_lane"] == 2)
        for i in np.flatnonzero(valid):
            need, dx, dv = _need(prev, i), prev["av_x"][i] - prev["tv_x"][i], \
                prev["av_v"][i] - prev["tv_v"][i]
            mu = {phi: _svo_prediction(phi, st["tv_v"][i], st["tv_v0"][i], need, dx, dv)
                  for phi in (60.0, 5.0)}  # the two classes' mean SVO
            a = st["tv_a"][i]
            llr = ((a - mu[5.0]) ** 2 - (a - mu[60.0]) ** 2) / (2 * SIGMA ** 2)
            log_odds[i] = min(max(log_odds[i] + llr, -BOUND), BOUND)
            assert obs[i, -1] == pytest.approx(1 / (1 + math.exp(-log_odds[i])), abs=1e-5)
            checked += 1
        prev = st
    assert checked >= 20
    assert np.any(np.abs(log_odds[valid] - prior) > 1.0)  # the evidence moved the belief


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_an_env_that_resets_starts_again_at_the_prior(backend):
    n = 3 if backend == "batch" else 2
    config = {**FAST_ENV, "p_yield": 0.3}
    env = make_method_env(get_method("DQN-YI-belief"), n, backend, config)
    obs, _ = env.reset(seed=2)
    np.testing.assert_allclose(obs[:, -1], 0.3, rtol=1e-6)
    seen_reset = False
    for _ in range(40):
        obs, _, term, trunc, info = env.step(np.full(n, 1))
        done = term | trunc
        if done.any():
            np.testing.assert_allclose(obs[done, -1], 0.3, rtol=1e-6)  # the new episode's
            assert all(info["final_obs"][i].shape == obs[i].shape for i in np.flatnonzero(done))
            seen_reset = True
            break
    assert seen_reset


def test_the_method_and_a_short_training_run(tmp_path):
    m = get_method("DQN-YI-belief")
    assert m.algo == "dqn" and m.observation.kind is ObservationKind.BELIEF
    assert m.observation.shows_p_yield and not m.observation.sees_intention  # no model needed
    env = make_method_env(m, 2, "batch", {"preset": "dense", **FAST_ENV})
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, env.base_dim + 4)  # a P(yield) per TV of the stream
    files = train(TrainSettings("DQN-YI-belief", seed=1, num_envs=2, episodes=6,
                                checkpoint_every=2, env_config=FAST_ENV, tensorboard=False),
                  tmp_path, progress=False).files
    assert len(files.read_episodes()) == 6 and files.policy.is_file()
