"""DQN-YI in a stream of TVs: P(yield) pair by pair, the observations of the
intention and oracle wrappers per TV, and the `estimate` policy's trust TV by TV."""

from __future__ import annotations

import math

import numpy as np
import pytest

from socialdrive.agents.observations import (
    INTERACTION_KEYS,
    FlatObservation,
    IntentionObservation,
    OracleObservation,
    yield_probability,
)
from socialdrive.intent import load_default_model
from socialdrive.intent.bayesnet import PyAgrumPosterior
from socialdrive.runs.envs import make_vector_env
from socialdrive.sim.policies import PolicyState, gap_rule_actions
from socialdrive.studies.voi import value as voi

TV_KEYS = [k for k in INTERACTION_KEYS if k.startswith("tv_")]
#: a dense, mixed stream of three TVs, short episodes (a few end within the test)
STREAM3 = {"tv_count": 3, "p_yield": 0.5, "duration": 3, "tv_gap": [0.0, 20.0],
           "tv_headway_median": 0.8, "tv_headway_min": 0.3}


@pytest.fixture(scope="module")
def model():
    return load_default_model("sim")


def _column(state, j):
    """The k = 1 interaction state of the AV and TV j."""
    return {k: (v[:, j] if k.startswith("tv_") else v) for k, v in state.items()}


def _hand_state(n, k, seed):
    rng = np.random.default_rng(seed)
    av_x = rng.uniform(0, 50, n)
    tv_x = av_x[:, None] + rng.uniform(-30, 30, (n, k))
    return {"av_x_prev": av_x - rng.uniform(0.5, 3.5, n), "av_x": av_x,
            "tv_x_prev": tv_x - rng.uniform(0.5, 3.5, (n, k)), "tv_x": tv_x,
            "av_v": rng.uniform(5, 35, n), "tv_v": rng.uniform(5, 35, (n, k)),
            "av_a": rng.uniform(-3, 2, n), "tv_a": rng.uniform(-5, 2, (n, k))}


@pytest.mark.parametrize(("n", "k"), [(5, 3), (3, 3), (4, 2)])  # n == k: no silent broadcast
def test_yield_probability_pair_by_pair(model, n, k):
    state = _hand_state(n, k, seed=10 * n + k)
    p = yield_probability(model, state)
    assert p.shape == (n, k)
    for j in range(k):
        pj = yield_probability(model, _column(state, j))
        assert pj.shape == (n,)
        np.testing.assert_array_equal(p[:, j], pj)
    assert np.ptp(p) > 0.05  # the columns differ: not one TV's P broadcast


def test_yield_probability_of_one_pair_is_pyagrums(model):
    """Row 1, TV 2: the evidence worked by hand (SVO = atan2 of the displacements, AV minus TV
    for RA, RV, RD), P(yield) from pyAgrum's LazyPropagation on the same network."""
    state = _hand_state(3, 3, seed=4)
    i, j = 1, 2
    d_tv = state["tv_x"][i, j] - state["tv_x_prev"][i, j]
    d_av = state["av_x"][i] - state["av_x_prev"][i]
    ev = {"SVO": [math.degrees(math.atan2(d_av, d_tv))],
          "RA": [state["av_a"][i] - state["tv_a"][i, j]],
          "RV": [state["av_v"][i] - state["tv_v"][i, j]],
          "RD": [state["av_x"][i] - state["tv_x"][i, j]]}
    want = PyAgrumPosterior(model).posterior_yield(ev)[0]
    assert yield_probability(model, state)[i, j] == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_intention_observation_holds_each_tvs_p(model, backend):
    env = IntentionObservation(make_vector_env(3, backend, config=STREAM3), model)
    flat = FlatObservation(make_vector_env(3, backend, config=STREAM3))
    base = flat.single_observation_space.shape[0]
    assert env.tv_count == 3 and env.extra_dim == 3
    assert env.single_observation_space.shape == (base + 3,)
    obs, infos = env.reset(seed=3)
    flat.reset(seed=3)
    assert obs.shape == (3, base + 3)
    rng = np.random.default_rng(0)
    saw_done = False
    for _ in range(8):
        actions = rng.integers(0, 5, 3)
        obs, _, term, trunc, infos = env.step(actions)
        flat_obs, *_ = flat.step(actions)
        assert np.array_equal(obs[:, :base], flat_obs)
        state = env.unwrapped.interaction_state()
        for j in range(3):  # column base + j: TV j's P(yield), as the k = 1 function gives it
            np.testing.assert_allclose(obs[:, base + j], yield_probability(model, _column(state, j)),
                                       rtol=0, atol=1e-6)
        done = term | trunc
        if done.any():
            saw_done = True
            fi = infos["final_info"]["interaction"]
            for i in np.flatnonzero(done):
                assert infos["final_obs"][i].shape == (base + 3,)
                for j in range(3):
                    pair = {k: np.atleast_1d(fi[k][i][j] if k in TV_KEYS else fi[k][i])
                            for k in INTERACTION_KEYS}
                    assert infos["final_obs"][i][base + j] == pytest.approx(
                        float(yield_probability(model, pair)[0]), abs=1e-6)
    assert saw_done


def test_oracle_observation_holds_each_tvs_intention():
    env = OracleObservation(make_vector_env(4, config=STREAM3))
    base = env.base_dim
    assert env.single_observation_space.shape == (base + 3,)
    obs, infos = env.reset(seed=1)
    seen, saw_done = set(), False
    for _ in range(8):
        want = np.array([[lab == "yielding" for lab in s.split(",")]
                         for s in infos["tv_intentions"]], float)
        np.testing.assert_array_equal(obs[:, base:], want)
        seen |= {tuple(r) for r in want}
        obs, _, term, trunc, infos = env.step(np.ones(4, int))
        done = term | trunc
        for i in np.flatnonzero(done):
            saw_done = True
            labels = infos["final_info"]["tv_intentions"][i].split(",")
            np.testing.assert_array_equal(infos["final_obs"][i][base:],
                                          [lab == "yielding" for lab in labels])
    assert saw_done and len(seen) > 2  # mixed streams: the columns are not all alike


def test_wrappers_need_the_envs_tv_count():
    env = make_vector_env(2, config={"tv_count": 2})
    with pytest.raises(ValueError, match="tv_count=3 but the env has tv_count=2"):
        OracleObservation(env, tv_count=3)
    assert OracleObservation(env, tv_count=2).extra_dim == 2


def test_estimate_trusts_tv_by_tv(model, monkeypatch):
    """k = 2 by hand: in env 0 TV 0 looks like a yielder and TV 1 like a passer, in env 1 the
    other way round: the trust passed to the gap rule is [[T, F], [F, T]]."""
    g = {name: model.variables[name].gaussian for name in model.variables}
    # the AV's frame and each TV's, chosen so that the features are a class's means
    av = {"av_x_prev": 0.0, "av_x": 2.0, "av_v": 20.0, "av_a": 0.0}

    def tv(label):
        svo = np.radians(g["SVO"][label].mu)
        d_tv = 2.0 / np.tan(svo)  # atan2(d_av, d_tv) = SVO, d_av = 2 m
        x = av["av_x"] - g["RD"][label].mu
        return {"tv_x_prev": x - d_tv, "tv_x": x, "tv_v": av["av_v"] - g["RV"][label].mu,
                "tv_a": av["av_a"] - g["RA"][label].mu}

    y, p = tv("yielding"), tv("passing")
    inter = {**{k: np.full(2, v) for k, v in av.items()},
             **{k: np.array([[y[k], p[k]], [p[k], y[k]]]) for k in TV_KEYS}}
    probs = yield_probability(model, inter)
    assert probs[0, 0] > 0.5 > probs[0, 1] and probs[1, 1] > 0.5 > probs[1, 0]
    state = PolicyState(x=np.array([[0.0, 30.0, inter["tv_x"][0, 0], inter["tv_x"][0, 1]],
                                    [0.0, 30.0, inter["tv_x"][1, 0], inter["tv_x"][1, 1]]]),
                        v=np.full((2, 4), 20.0), target_lane=np.array([[2, 2, 1, 1]] * 2),
                        start_lane=2)
    seen = []
    real = voi.gap_rule_actions

    def spy(s, trust, **kwargs):
        seen.append((np.array(trust), kwargs))
        return real(s, trust, **kwargs)

    monkeypatch.setattr(voi, "gap_rule_actions", spy)
    actions = voi.EstimatorPolicy(voi.NetworkEstimator(model), 0.5, {})(state, inter,
                                                                 np.zeros(2, dtype=bool))
    expected = np.array([[True, False], [False, True]])
    assert len(seen) == 1
    trust, kwargs = seen[0]
    assert trust.shape == (2, 2) and (trust == expected).all()
    np.testing.assert_array_equal(actions, gap_rule_actions(state, expected, **kwargs))
