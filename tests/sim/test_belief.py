"""The belief filter (`socialdrive.sim.belief`): a hand-worked update, its reset, clip and
peek, that it separates the classes on the batch backend, and that both backends give the same
beliefs on the same episodes."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import socialdrive  # noqa: F401  (registers the env)
from socialdrive.sim.batch.from_highway import scenarios_of
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.belief import BeliefFilter, BeliefSettings, population_draws
from socialdrive.sim.constants import ENV_ID, INTERACTION_STATE_KEYS
from socialdrive.sim.highway.policies import make_policy

#: one TV, its reaction time fixed (0.4 s: the percept one policy step old), one draw per class
#: (the SVO at each class's mean, 60 and 5 deg)
CONFIG = {"tv_reaction_time": 0.4}


def _state(tv_a: float, **over) -> dict[str, float]:
    """One env's interaction state: the AV (lane 2, x 100, 30 m/s, no lateral motion) 20 m
    behind a 25 m/s leader (stuck: merge pressure 1 with the default anticipation), the TV in
    lane 1 10 m behind it at its desired speed 30 m/s, no leader (its IDM wish 0)."""
    st = {k: 0.0 for k in INTERACTION_STATE_KEYS}
    st.update(av_x=100.0, av_x_prev=97.0, tv_x=90.0, tv_x_prev=87.0, av_v=30.0, tv_v=30.0,
              tv_v0=30.0, tv_a=tv_a, tv_has_leader=0.0, tv_leader_gap=math.nan,
              tv_leader_v=math.nan, av_y=8.0, av_vy=0.0, av_lane=2.0, tv_lane=1.0,
              av_has_leader=1.0, av_leader_gap=20.0, av_leader_v=25.0)
    st.update(over)
    return st


def _hand_llr(a: float, sigma: float) -> float:
    """The svo model by hand: a_gap = 2 (dx - L - yield_gap + dv T) / T^2 = 2 (10 - 5 - 10) / 4
    = -2.5 m/s^2, a* = kappa sin(phi) a_gap / (cos(phi) + kappa sin(phi)), kappa = 2."""
    def a_star(phi_deg):
        c, s = math.cos(math.radians(phi_deg)), 2.0 * math.sin(math.radians(phi_deg))
        return s * -2.5 / (c + s)
    mu_y, mu_p = a_star(60.0), a_star(5.0)
    assert mu_y == pytest.approx(-1.940, abs=1e-3) and mu_p == pytest.approx(-0.372, abs=1e-3)
    return ((a - mu_p) ** 2 - (a - mu_y) ** 2) / (2 * sigma ** 2)


def test_one_update_is_the_hand_worked_likelihood_ratio():
    f = BeliefFilter(CONFIG, 1, settings=BeliefSettings(sigma=0.5, bound=50.0, draws=1))
    prior = math.log((16 / 36) / (20 / 36))
    assert f.lags.tolist() == [1]
    p0 = f.update(_state(0.0), fresh=True)
    assert p0[0, 0] == pytest.approx(16 / 36)
    # a yielder's braking: the log-odds rise by the ratio of the two Gaussians
    f.update(_state(-1.9))
    assert f.state.log_odds[0, 0] == pytest.approx(prior + _hand_llr(-1.9, 0.5), rel=1e-9)
    assert f.state.log_odds[0, 0] > prior + 4.0
    # a passer's near-constant speed: they fall again
    before = f.state.log_odds[0, 0]
    f.update(_state(-0.3))
    assert f.state.log_odds[0, 0] == pytest.approx(before + _hand_llr(-0.3, 0.5), rel=1e-9)
    assert f.state.log_odds[0, 0] < before


def test_no_merge_pressure_no_evidence():
    """Without the AV's need (no leader ahead of it, no signal) both classes drive IDM."""
    f = BeliefFilter(CONFIG, 1, settings=BeliefSettings(draws=4))
    free = {"av_has_leader": 0.0, "av_leader_gap": math.inf, "av_leader_v": 0.0}
    f.update(_state(0.0, **free), fresh=True)
    for a in (0.0, -1.0, 0.5):
        f.update(_state(a, **free))
        assert f.state.log_odds[0, 0] == pytest.approx(f.prior, abs=1e-12)


def test_the_signal_is_merge_pressure_too():
    """The AV moving toward the TV's lane (lateral speed -0.5 m/s, lane 1 is to its left)."""
    f = BeliefFilter(CONFIG, 1, settings=BeliefSettings(sigma=0.5, bound=50.0, draws=1))
    signal = {"av_has_leader": 0.0, "av_leader_gap": math.inf, "av_leader_v": 0.0,
              "av_vy": -0.5}
    f.update(_state(0.0, **signal), fresh=True)
    f.update(_state(-1.9, **signal))
    assert f.state.log_odds[0, 0] == pytest.approx(f.prior + _hand_llr(-1.9, 0.5), rel=1e-9)


def test_clip_reset_and_peek():
    f = BeliefFilter(CONFIG, 2, settings=BeliefSettings(sigma=0.5, bound=3.0, draws=1))
    both = {k: np.array([v, v]) for k, v in _state(-1.9).items()}
    f.update(both, fresh=np.array([True, True]))
    for _ in range(4):
        f.update(both)
    np.testing.assert_allclose(f.state.log_odds, 3.0)  # clipped at the bound
    peeked = f.peek(both, fresh=np.array([False, True]))
    np.testing.assert_allclose(f.state.log_odds, 3.0)  # peek keeps nothing
    assert peeked[0, 0] == pytest.approx(1 / (1 + math.exp(-3.0)))
    assert peeked[1, 0] == pytest.approx(16 / 36)
    p = f.update(both, fresh=np.array([False, True]))  # env 1 reset: prior, history cleared
    assert p[1, 0] == pytest.approx(16 / 36) and f.state.count.tolist() == [6, 1]
    f.update(both)  # env 1's percept of the reset frame is the first: evidence again
    assert f.state.log_odds[1, 0] > f.prior + 3.0 - 1e-9 or f.state.log_odds[1, 0] == 3.0


def test_population_draws_follow_the_config():
    pop = population_draws({"preset": "interactive"}, 10)
    assert pop.reaction.min() > 0.5 and pop.reaction.max() < 1.5  # tv_reaction_time [0.5, 1.5]
    assert np.all((pop.delta > 3.5) & (pop.delta < 4.5))
    assert abs(np.mean(pop.svo["yielding"]) - 60.0) < 3 and abs(np.median(pop.svo["passing"]) - 5) < 1
    fixed = population_draws({"tv_svo_deg": 30.0}, 3)
    assert fixed.svo["yielding"].tolist() == fixed.svo["passing"].tolist() == [30.0] * 3


@pytest.mark.parametrize("preset", ["interactive", "us101"])
def test_the_filter_separates_yielders_from_passers_on_the_batch_backend(preset):
    from sklearn.metrics import roc_auc_score

    n = 120
    env = BatchVectorEnv(n, {"preset": preset}, seed=3)
    env.reset()
    f = BeliefFilter(env.config, n)
    yields = env.sim.intentions == "yielding"  # (n, k), the first episodes'
    f.update(env.interaction_state(), fresh=True)
    act = make_batch_policy("cautious")
    alive = np.ones(n, dtype=bool)
    for _ in range(8):
        _, _, term, trunc, _ = env.step(act(env.sim))
        alive &= ~(term | trunc)
        p = f.update(env.interaction_state(), fresh=term | trunc)
    y, p = yields[alive].ravel(), p[alive].ravel()
    assert roc_auc_score(y, p) > 0.75
    assert p[y].mean() > p[~y].mean() + 0.2


@pytest.mark.parametrize(("config", "episodes"), [({"preset": "interactive"}, 10),
                                                  ({"preset": "dense"}, 4)])
def test_batch_and_highway_beliefs_agree_on_the_same_episodes(config, episodes):
    """The same episodes (the highway-env draws injected into the batch backend), the same
    actions: the two filters, the batch one over N envs and one per highway-env episode over
    its arrays of shape (1, k), give the same P(yield) at every policy step."""
    envs = [gym.make(ENV_ID, config=config).unwrapped for _ in range(episodes)]
    for i, e in enumerate(envs):
        e.reset(seed=100 + i)
    vec = BatchVectorEnv(episodes, config)
    _, info = vec.reset(options={"scenarios": scenarios_of(envs)})
    batch = BeliefFilter(vec.config, episodes)
    pb = batch.update(info["interaction"], fresh=True)
    highway = [BeliefFilter(e.config, 1) for e in envs]
    ph = [h.update(e.interaction_state(), fresh=True) for h, e in zip(highway, envs, strict=True)]
    policies = [make_policy("cautious") for _ in envs]
    live = np.ones(episodes, dtype=bool)
    steps, moved = 0, 0.0
    while live.any():
        for i in np.flatnonzero(live):
            np.testing.assert_allclose(pb[i], ph[i][0], rtol=0, atol=1e-6)
        actions = np.array([policies[i](e) if live[i] else 1 for i, e in enumerate(envs)])
        _, _, term, trunc, info = vec.step(actions)
        done = term | trunc
        inter = {k: np.asarray(v).copy() for k, v in info["interaction"].items()}
        if done.any():  # the ended envs' own last state, as the highway-env episode ends
            for k in inter:
                inter[k][done] = np.asarray(info["final_info"]["interaction"][k])[done]
        pb = batch.update(inter)
        for i in np.flatnonzero(live):
            envs[i].step(int(actions[i]))
            ph[i] = highway[i].update(envs[i].interaction_state())
            moved = max(moved, float(np.max(np.abs(ph[i] - 16 / 36))))
        for i in np.flatnonzero(live & done):
            np.testing.assert_allclose(pb[i], ph[i][0], rtol=0, atol=1e-6)
        live &= ~done
        steps += 1
    assert steps > 5 and moved > 0.3  # the beliefs did move
