"""`socialdrive.make_vec`: the same VectorEnv API, info keys and dtypes on both backends."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import socialdrive
from socialdrive.sim.constants import INTERACTION_STATE_KEYS

N = 4


def _structure(info):
    out = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = _structure(value)
        elif key == "final_obs":
            out[key] = (value.dtype, value.shape)
        else:
            out[key] = (np.asarray(value).dtype, np.asarray(value).shape)
    return out


def _until_final(env, seed=0, max_steps=60):
    rng = np.random.default_rng(seed)
    for _ in range(max_steps):
        step = env.step(rng.integers(0, 5, size=N))
        if "final_info" in step[4]:
            return step
    raise AssertionError("no episode ended")


@pytest.fixture(scope="module")
def envs():
    return {b: socialdrive.make_vec(N, backend=b, seed=3) for b in ("batch", "highway")}


def test_both_are_vector_envs_with_same_step_autoreset(envs):
    for env in envs.values():
        assert isinstance(env, VectorEnv)
        assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
        assert env.num_envs == N
    assert envs["batch"].single_observation_space == envs["highway"].single_observation_space
    assert envs["batch"].action_space == envs["highway"].action_space


def test_same_info_keys_and_dtypes(envs):
    resets = {b: e.reset(seed=5) for b, e in envs.items()}
    assert _structure(resets["batch"][1]) == _structure(resets["highway"][1])
    for b in envs:
        assert resets[b][0].dtype == np.float32 and resets[b][0].shape == (N, 3, 4)
        assert (resets[b][1]["action"] == -1).all()
    steps = {b: e.step(np.ones(N, dtype=np.int64)) for b, e in envs.items()}
    assert _structure(steps["batch"][4]) == _structure(steps["highway"][4])
    for k in range(1, 4):
        assert steps["batch"][k].dtype == steps["highway"][k].dtype
    finals = {b: _until_final(e) for b, e in envs.items()}
    fb, fh = finals["batch"][4], finals["highway"][4]
    assert set(fb) == set(fh)
    assert _structure(fb["final_info"]) == _structure(fh["final_info"])


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_interaction_state_and_autoreset(envs, backend):
    env = envs[backend]
    env.reset(seed=1)
    state = env.interaction_state()
    assert tuple(state) == INTERACTION_STATE_KEYS  # the paper's inputs, then RES's
    for value in state.values():
        assert value.dtype == np.float64 and value.shape == (N,)
    np.testing.assert_array_equal(state["av_x_prev"], state["av_x"])
    np.testing.assert_array_equal(state["tv_x_prev"], state["tv_x"])
    obs, _, term, trunc, info = _until_final(env, seed=2)
    done = term | trunc
    assert (info["_final_obs"] == done).all()
    state = env.interaction_state()
    for i in np.flatnonzero(done):  # reset in the same step: a fresh episode
        assert info["final_obs"][i].shape == obs[i].shape
        assert info["action"][i] == -1 and not info["lane_change_completed"][i]
        assert state["av_x_prev"][i] == state["av_x"][i] and state["av_a"][i] == 0.0
    for i in np.flatnonzero(~done):  # 0.1 s apart: x advanced by about v * 0.1
        assert 0 < state["av_x"][i] - state["av_x_prev"][i] < 0.1 * 45


def test_bad_arguments():
    with pytest.raises(ValueError, match="backend"):
        socialdrive.make_vec(2, backend="gpu")
    with pytest.raises(ValueError, match="num_envs"):
        socialdrive.make_vec(0)
    with pytest.raises(ValueError, match="fv_gap"):
        socialdrive.make_vec(2, config={"fv_gap": -3})
    env = socialdrive.make_vec(2, seed=0)
    with pytest.raises(ValueError, match="tv_speed"):
        env.reset(options={"scenarios": {"tv_intention": ["yielding", "passing"]}})


def test_highway_interaction_state_is_the_frame_log(envs):
    env = envs["highway"]
    env.reset(seed=7)
    for _ in range(3):
        env.step(np.ones(N, dtype=np.int64))
    state = env.interaction_state()
    for i, e in enumerate(env.envs):
        log = e.unwrapped.frame_log()
        for role in ("av", "tv"):
            assert state[f"{role}_x"][i] == log[-1][f"{role}_x"]
            assert state[f"{role}_x_prev"][i] == log[-2][f"{role}_x"]
            assert state[f"{role}_v"][i] == log[-1][f"{role}_speed"]
            assert state[f"{role}_a"][i] == log[-1][f"{role}_acc"]
