import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from socialdrive.agents.observations import (
    INTERACTION_KEYS,
    FlatObservation,
    HistoryObservation,
    IntentionObservation,
    OracleObservation,
)
from socialdrive.features.interaction import step_features
from socialdrive.intent.model_io import load_model
from socialdrive.intent.posterior import posterior_yield
from socialdrive.runs.envs import make_vector_env
from tests.sim.helpers import make_env


def _p_from_env(venv, model):
    s = venv.unwrapped.interaction_state()
    return posterior_yield(model, step_features(*(s[k] for k in INTERACTION_KEYS)))


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_intention_observation_appends_the_posterior_of_each_env(intent_model_path, backend):
    model = load_model(intent_model_path)
    base = make_vector_env(3, backend, config={"duration": 3})
    flat = FlatObservation(make_vector_env(3, backend, config={"duration": 3}))
    env = IntentionObservation(base, model)
    flat.reset(seed=5)
    obs, _ = env.reset(seed=5)
    assert obs.shape == (3, 13) and env.single_observation_space.shape == (13,)
    rng = np.random.default_rng(0)
    saw_done = False
    ps = []
    for _ in range(8):
        actions = rng.integers(0, 5, 3)
        obs, _, term, trunc, infos = env.step(actions)
        flat_obs, *_ = flat.step(actions)
        assert np.allclose(obs[:, -1], _p_from_env(env, model), atol=1e-6)
        assert np.array_equal(obs[:, :12], flat_obs)  # the same Kinematics observation
        ps.extend(obs[:, -1])
        done = term | trunc
        if done.any():
            saw_done = True
            i = int(np.flatnonzero(done)[0])
            fi = infos["final_info"]["interaction"]
            want = posterior_yield(model, step_features(*(fi[k][i] for k in INTERACTION_KEYS)))
            assert infos["final_obs"][i][-1] == pytest.approx(float(want), abs=1e-6)
            assert infos["final_obs"][i].shape == (13,)
    assert saw_done
    assert np.ptp(ps) > 0.01  # the posterior moves: it is not a constant column


def test_oracle_sees_the_true_intention():
    env = OracleObservation(make_vector_env(4, config={"duration": 2}))
    obs, infos = env.reset(seed=0)
    for _ in range(6):
        want = np.array([lab == "yielding" for lab in infos["tv_intention"]], float)
        assert (obs[:, -1] == want).all()
        obs, _, _, _, infos = env.step(np.ones(4, int))


def test_history_stacks_observations_newest_first():
    env = HistoryObservation(make_vector_env(2, config={"duration": 3}), k=3)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 36)
    assert (obs[:, 12:] == 0).all() and (obs[:, :12] != 0).any()
    prev = obs
    obs, _, term, trunc, _ = env.step(np.ones(2, int))
    assert not (term | trunc).any()
    assert np.array_equal(obs[:, 12:24], prev[:, :12])


def test_flat_observation_and_same_step_requirement():
    env = FlatObservation(make_vector_env(2))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 12)
    next_step = SyncVectorEnv([make_env, make_env], autoreset_mode=AutoresetMode.NEXT_STEP)
    with pytest.raises(ValueError, match="SAME_STEP"):
        FlatObservation(next_step)
