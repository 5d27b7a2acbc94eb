"""Intention estimators of your own (`agents.estimators`): a toy estimator, written here, seen by
DQN-YI on the vector envs and on one env, scored by `evaluate` and by `voi`. The references: a
constant P(yield) appended by a wrapper written here; the gap rules trusting and wary (what
`estimate`'s rule becomes when every TV is believed to yield, or none); the vector wrapper
env by env."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import VectorWrapper
from typer.testing import CliRunner

import socialdrive
from socialdrive.agents.estimators import load_estimator
from socialdrive.agents.methods import get_method, make_agent
from socialdrive.agents.observations import EstimateObservation, EstimateWrapper
from socialdrive.cli import app
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.evaluate import evaluate_policy


class Const:
    """A toy estimator: every TV yields with probability `p`, whatever it does."""

    keys = ("av_x", "tv_x")

    def __init__(self, p: float = 1.0) -> None:
        self.p = p

    def reset(self, num_envs, tv_count, config):
        self.shape = (num_envs, tv_count)

    def estimate(self, state, fresh):
        return np.full(self.shape, self.p)


def never() -> Const:
    return Const(0.0)


def third() -> Const:
    return Const(0.3)


class _Appended(VectorWrapper):
    """The reference: DQN's flat observation and `p` appended `k` times (written here)."""

    def __init__(self, env, p, k):
        super().__init__(env)
        self.p, self.k = p, k
        dim = env.single_observation_space.shape[0] + k
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.num_envs, dim),
                                                np.float32)

    def _add(self, obs):
        return np.concatenate([obs, np.full((obs.shape[0], self.k), self.p, np.float32)], 1)

    def reset(self, **kw):
        obs, info = self.env.reset(**kw)
        return self._add(obs), info

    def step(self, a):
        obs, r, te, tr, info = self.env.step(a)
        return self._add(obs), r, te, tr, info


def test_dqn_yi_sees_a_toy_estimators_p_yield_and_scores_as_with_it_appended_by_hand(
        monkeypatch):
    config = {"preset": "dense"}
    m = get_method("DQN-YI")
    probe = make_method_env(m, 1, "batch", config)
    agent = make_agent(m, probe.single_observation_space.shape, 5, seed=4)
    probe.close()
    got = evaluate_policy(agent, m, 40, 8, env_config=config, estimator=Const(0.3))
    from socialdrive.runs import evaluate as evaluate_module

    real = evaluate_module.make_method_env

    def by_hand(method, num_envs, backend, cfg, model=None, estimator=None, **kw):
        base = real(get_method("DQN"), num_envs, backend, cfg)
        return _Appended(base, 0.3, 4)  # dense: four TVs

    monkeypatch.setattr(evaluate_module, "make_method_env", by_hand)
    want = evaluate_policy(agent, m, 40, 8, env_config=config)
    keys = ("crashed", "success", "return", "length", "env", "index")
    assert [tuple(r[k] for k in keys) for r in got] == [tuple(r[k] for k in keys) for r in want]


def test_the_one_env_wrapper_gives_the_vector_wrappers_numbers_env_by_env():
    for spec in ("sim", "belief"):
        one = EstimateWrapper(gym.make(socialdrive.ENV_ID, config={"preset": "dense"}),
                              load_estimator(spec))
        vec = EstimateObservation(socialdrive.make_vec(1, backend="highway",
                                                       config={"preset": "dense"}, seed=3),
                                  load_estimator(spec))
        obs, _ = one.reset(seed=3)
        vobs, _ = vec.reset(seed=3)
        assert obs.shape == vobs.shape[1:] and np.allclose(obs, vobs[0])
        rng = np.random.default_rng(0)
        for _ in range(12):
            a = int(rng.integers(0, 5))
            obs, _, term, trunc, _ = one.step(a)
            vobs, *_ = vec.step(np.array([a]))
            if term or trunc:
                break
            np.testing.assert_allclose(obs, vobs[0], atol=1e-6)


def test_voi_plays_a_toy_estimator_as_the_gap_rule_it_makes():
    """P(yield) 1 for every TV: `estimate`'s rule trusts them all (trusting's outcomes); 0:
    it trusts none (wary's), episode by episode."""
    from socialdrive.studies.voi.value import VoiSettings, run_voi

    s = VoiSettings(episodes=150, config={"preset": "interactive"}, planners=False,
                    estimators=(("always", Const(1.0)), ("never", Const(0.0))))
    out = run_voi(s, progress=False)
    assert out["estimate[always]"] == out["trusting"]
    assert out["estimate[never]"] == out["wary"]
    assert out["trusting"] != out["wary"]  # (the two rules differ on these episodes)


def test_the_commands_take_an_estimator_of_your_own(tmp_path):
    spec = "tests.agents.test_estimators:never"
    r = CliRunner().invoke(app, ["voi", "--preset", "interactive", "--episodes", "40",
                                 "--no-planners", "--estimator", spec])
    assert r.exit_code == 0, r.output
    assert f"estimate[{spec}]" in r.output
    m = get_method("DQN-YI")
    probe = make_method_env(m, 1, "batch", {})
    agent = make_agent(m, probe.single_observation_space.shape, 5, seed=1)
    probe.close()
    agent.save(tmp_path / "policy.pt")
    out = tmp_path / "s.json"
    r = CliRunner().invoke(app, ["evaluate", "--method", "DQN-YI", "--policy",
                                 str(tmp_path / "policy.pt"), "--episodes", "20", "--num-envs",
                                 "4", "--estimator", "tests.agents.test_estimators:third",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert set(json.loads(out.read_text())) >= {"success_rate", "collision_rate"}
    r = CliRunner().invoke(app, ["evaluate", "--method", "DQN", "--policy",
                                 str(tmp_path / "policy.pt"), "--estimator", "belief"])
    assert r.exit_code == 2


@pytest.mark.parametrize("spec,needle", [
    ("nope", "want one of network, belief"),
    ("tests.agents.test_estimators:nothing_here", "cannot import it"),
    ("json:dumps", "is not an estimator"),
])
def test_a_bad_estimator_is_refused_naming_it(spec, needle):
    with pytest.raises(ValueError, match=needle):
        load_estimator(spec)


def test_an_estimate_outside_0_1_is_refused_naming_the_estimator():
    env = EstimateObservation(socialdrive.make_vec(2, config={"preset": "dense"}, seed=0),
                              Const(1.5))
    with pytest.raises(ValueError, match="Const: P\\(yield\\) outside"):
        env.reset(seed=0)


def test_voi_plays_a_toy_estimator_on_highway_env_as_the_gap_rule_it_makes():
    """The same on the highway backend (stock highway-env's vehicles), episode by episode."""
    from socialdrive.intent import load_default_model
    from socialdrive.progress import Progress
    from socialdrive.studies.voi.value import VoiSettings, _highway_outcomes

    s = VoiSettings(episodes=3, backend="highway", config={"preset": "interactive"},
                    planners=False, estimators=(("always", Const(1.0)), ("never", Const(0.0))))
    model = load_default_model("sim")
    out = {name: _highway_outcomes(name, s, model, Progress(3, name, enabled=False))
           for name in ("estimate[always]", "estimate[never]", "trusting", "wary")}
    assert out["estimate[always]"] == out["trusting"]
    assert out["estimate[never]"] == out["wary"]
    assert out["trusting"] != out["wary"]  # (the two rules differ on these episodes)
