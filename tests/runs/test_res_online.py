"""DQN-YI+RES: RES computed online from `interaction_state()` equals the recorded RES
of the same episode, P(yield) with RES is pyAgrum's, the paper's model is unchanged, and the
method takes only a model with the RES node."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import socialdrive  # noqa: F401  (registers the env)
from socialdrive.agents.methods import get_method
from socialdrive.agents.observations import (
    IntentionObservation,
    online_feature,
    state_keys,
    yield_probability,
)
from socialdrive.features.interaction import FEATURES, step_features
from socialdrive.features.residual import RES
from socialdrive.intent import default_model_path, load_default_model
from socialdrive.intent.bayesnet import PyAgrumPosterior
from socialdrive.intent.posterior import posterior_yield
from socialdrive.runs.envs import make_method_env, make_vector_env, resolve_model
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.constants import AV, ENV_ID, FV, INTERACTION_KEYS, TV
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.interactions import as_case_log, features_from_log
from tests.cli.refusal import refused


@pytest.fixture(scope="module")
def res_model():
    return load_default_model("interactive_res")


def _online(state, j):
    """TV j's online RES (a scalar) from a LaneChangeEnv's interaction state."""
    return float(np.atleast_1d(online_feature(state, RES))[j])


@pytest.mark.parametrize("tv_count", [1, 2])
def test_online_res_is_the_recorded_res_highway(tv_count):
    """highway-env, `merge` (the AV merges in front of the TV: its leader turns from none to
    the AV): at every policy step, RES from `interaction_state()` equals `features_from_log`
    on the episode's frame log (from frame 0: the recorder's desired speed is then the
    online one) at the same frame; TV j of a stream via the recorder's column swap."""
    config = {"preset": "interactive", "tv_count": tv_count}
    env = gym.make(ENV_ID, config=config).unwrapped
    leaders = set()
    for seed in (2, 3):  # the AV merges in front of the TV (2), behind it (3)
        env.reset(seed=seed)
        act = make_policy("merge", seed=seed)
        online = {0: [_online(env.interaction_state(), j) for j in range(tv_count)]}
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(act(env))
            done = term or trunc
            state = env.interaction_state()
            online[len(env.trace) - 1] = [_online(state, j) for j in range(tv_count)]
            leaders.add(float(np.atleast_1d(state["tv_has_leader"])[0]))
        log = pd.DataFrame(env.frame_log())
        frames = sorted(online)
        for j in range(tv_count):
            recorded = features_from_log(as_case_log(log, j), (RES,))[RES]
            np.testing.assert_allclose([online[f][j] for f in frames], recorded[frames],
                                       rtol=0, atol=1e-12, err_msg=f"seed {seed}, TV {j}")
    assert leaders == {0.0, 1.0}  # free road and a leader (the AV) both checked


def test_online_res_is_the_recorded_res_batch():
    """The batch backend: each env's first episode, its frames as `record_batch_interactions`
    logs them, against RES from `interaction_state()` at every policy step."""
    n = 6
    env = BatchVectorEnv(n, {"preset": "interactive"}, seed=11)
    env.reset()
    sim = env.sim
    sim.record = True
    act = make_batch_policy("merge", seed=np.random.SeedSequence([11, 1]))
    frames = [{"x": sim.state.x.copy(), "speed": sim.state.v.copy(), "acc": sim.state.acc.copy(),
               "lane": sim.state.lane.copy()}]
    online = [online_feature(env.interaction_state(), RES)]
    live = np.ones(n, dtype=bool)
    ends = np.zeros(n, dtype=np.int64)
    leaders = set()
    while live.any():
        leaders |= set(env.interaction_state()["tv_has_leader"][live])
        _, _, term, trunc, info = env.step(act(sim))
        frames += [{k: rec[k] for k in ("x", "speed", "acc", "lane")} for rec in sim.frame_records]
        done = term | trunc
        res = online_feature(env.interaction_state(), RES)
        final = online_feature(info["final_info"]["interaction"], RES) if done.any() else res
        online.append(np.where(done, final, res))
        ends[live & done] = len(frames)
        live &= ~done
    step = sim.frames  # simulation frames per policy step
    for i in range(n):
        log = pd.DataFrame({f"{role}_{f}": [fr[f][i, v] for fr in frames[:ends[i]]]
                            for role, v in (("av", AV), ("fv", FV), ("tv", TV))
                            for f in ("x", "speed", "acc", "lane")})
        recorded = features_from_log(log, (RES,))[RES]
        got = [online[s][i] for s in range(len(recorded[::step]))]
        np.testing.assert_allclose(got, recorded[::step], rtol=0, atol=1e-12, err_msg=f"env {i}")
    assert leaders == {0.0, 1.0}


def test_yield_probability_with_res_is_pyagrums(res_model):
    """One hand-made row: the paper's four features and RES worked by hand (IDM toward a
    leader 100 m ahead at 30 m/s, the TV at its desired speed 40 m/s, so the free term is 0),
    P(yield) against pyAgrum's LazyPropagation on the same network."""
    state = {"av_x_prev": 100.0, "av_x": 103.0, "tv_x_prev": 80.0, "tv_x": 84.0, "av_v": 30.0,
             "tv_v": 40.0, "av_a": 0.5, "tv_a": -2.0, "tv_has_leader": 1.0,
             "tv_leader_gap": 100.0, "tv_leader_v": 30.0, "tv_v0": 40.0}
    d_star = 10 + 40 * 1.5 + 40 * (40 - 30) / (2 * math.sqrt(3 * 5))
    res = -2.0 - (-3 * (d_star / 100) ** 2)  # 2.44 m/s^2: the TV brakes less than IDM asks
    ev = {"SVO": [math.degrees(math.atan2(3.0, 4.0))], "RA": [2.5], "RV": [-10.0], "RD": [19.0],
          RES: [res]}
    assert online_feature(state, RES) == pytest.approx(res, abs=1e-12)
    want = PyAgrumPosterior(res_model).posterior_yield(ev)[0]
    assert yield_probability(res_model, state) == pytest.approx(want, abs=1e-9)
    without = PyAgrumPosterior(res_model).posterior_yield({**ev, RES: [np.nan]})[0]
    assert abs(want - without) > 0.01  # RES's bin carries evidence here: it is not ignored


def test_paper_model_unchanged_by_the_res_inputs():
    """The paper's model: the same P(yield) with or without RES's inputs in the state, and it
    asks only for the paper's keys."""
    model = load_default_model("sim")
    assert state_keys(model) == INTERACTION_KEYS
    env = make_vector_env(4, "batch", {"preset": "interactive"})
    env.reset(seed=5)
    for _ in range(4):
        env.step(np.full(4, 0))
    state = env.interaction_state()
    paper = {k: state[k] for k in INTERACTION_KEYS}
    np.testing.assert_array_equal(yield_probability(model, state),
                                  yield_probability(model, paper))


def test_intention_observation_feeds_res(res_model):
    """IntentionObservation with a paper+res model: its P column is the posterior of the four
    features and the online RES of `info["interaction"]`, also in final_obs; and RES moves it."""
    env = make_method_env(get_method("DQN-YI+RES"), 4, "batch",
                          {"preset": "interactive", "duration": 3})
    assert isinstance(env, IntentionObservation) and env.model.features[-1] == RES
    obs, info = env.reset(seed=2)
    ended = moved = False
    for t in range(8):
        obs, _, term, trunc, info = env.step(np.full(4, 0 if t else 1))
        s = env.unwrapped.interaction_state()
        ev = step_features(*(s[k] for k in INTERACTION_KEYS))
        want = posterior_yield(res_model, {**ev, RES: online_feature(s, RES)})
        np.testing.assert_allclose(obs[:, -1], want, rtol=0, atol=1e-6)
        blind = posterior_yield(res_model, {**ev, RES: np.full(4, np.nan)})
        moved |= bool(np.any(np.abs(want - blind) > 0.01))
        for i in np.flatnonzero(term | trunc):
            fi = info["final_info"]["interaction"]
            fs = {k: fi[k][i] for k in fi if not k.startswith("_")}
            ev_f = step_features(*(fs[k] for k in INTERACTION_KEYS))
            p = posterior_yield(res_model, {**ev_f, RES: online_feature(fs, RES)})
            assert info["final_obs"][i][-1] == pytest.approx(float(p), abs=1e-6)
            ended = True
    assert ended and moved


def test_method_needs_a_res_model(tmp_path):
    """DQN-YI+RES: the packaged paper+res model by default; a model without RES is refused
    naming the method and the feature set, and DQN-YI refuses a RES model."""
    m = get_method("DQN-YI+RES")
    assert m.algo == "dqn" and m.observation.sees_intention
    assert (m.observation.feature_set, m.observation.default_model) == ("paper+res",
                                                                         "interactive_res")
    assert resolve_model(m, None).features[-1] == RES
    with pytest.raises(ValueError, match=r"DQN-YI\+RES needs .*RES.*'paper'"):
        resolve_model(m, default_model_path("sim"))
    with pytest.raises(ValueError, match=r"DQN-YI sees the paper's features.*DQN-YI\+RES"):
        resolve_model(get_method("DQN-YI"), default_model_path("interactive_res"))
    assert resolve_model(get_method("DQN-YI"), None).features == FEATURES


def test_train_cli_refuses_a_model_without_res(tmp_path):
    out = refused(["train", "--method", "DQN-YI+RES", "--model", str(default_model_path("sim")),
                   "--episodes", "2", "--out", str(tmp_path / "runs")],
                  "DQN-YI+RES needs", "paper+res", absent="wrote")
    assert "Traceback" not in out
