"""Every env a user can step refuses a bad action with a ValueError naming it and what is allowed.

The single envs (`socialdrive/LaneChange-v0`, raw and through `gym.make`, and the batch
`BatchSingleEnv`) take an int in 0..4, a numpy integer scalar or a 0-d integer array; both vector
backends take integer arrays of shape (num_envs,).  Bools and floats (even 1.0) are refused
(docs/scenario.md, "Actions").
"""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
from highway_env.envs.common.action import DiscreteMetaAction

import socialdrive
from socialdrive.sim.batch.single_env import BatchSingleEnv
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.highway.env import LaneChangeEnv

ALLOWED = "0..4 (0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT, 3 FASTER, 4 SLOWER)"
N = 3


def test_action_names_are_highway_envs():
    from socialdrive.sim.actions import ACTION_NAMES

    assert dict(enumerate(ACTION_NAMES)) == DiscreteMetaAction.ACTIONS_ALL


@pytest.fixture(scope="module")
def single_envs():
    return {"gym.make": gym.make(ENV_ID), "LaneChangeEnv": LaneChangeEnv(),
            "BatchSingleEnv": BatchSingleEnv()}


@pytest.fixture(scope="module")
def vector_envs():
    return {b: socialdrive.make_vec(N, backend=b, seed=0) for b in ("batch", "highway")}


SINGLE_ENVS = ("gym.make", "LaneChangeEnv", "BatchSingleEnv")


@pytest.mark.parametrize("name", SINGLE_ENVS)
@pytest.mark.parametrize("action, shown", [
    (5, "action 5 is not one of"), (-1, "action -1 is not one of"),
    (np.int64(7), "action 7 is not one of"), (np.array(9), "action 9 is not one of"),
])
def test_single_env_out_of_range(single_envs, name, action, shown):
    env = single_envs[name]
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape(f"{shown} {ALLOWED}")):
        env.step(action)


@pytest.mark.parametrize("name", SINGLE_ENVS)
@pytest.mark.parametrize("action, shown", [
    (1.5, "action 1.5 is a float"), (1.0, "action 1.0 is a float"),
    (np.float64(2.0), "action 2.0 is a float64"), (None, "action None is a NoneType"),
    ("1", "action '1' is a str"), (True, "action True is a bool"),
    (np.bool_(False), "action False is a bool"),
    (np.array([2]), "action array([2]) is an array of shape (1,) and dtype int64"),
    (np.array(1.0), "action 1.0 is an array of shape () and dtype float64"),
])
def test_single_env_not_an_integer(single_envs, name, action, shown):
    env = single_envs[name]
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape(shown) + ".*allowed: an int in "
                       + re.escape(ALLOWED)):
        env.step(action)


@pytest.mark.parametrize("name", SINGLE_ENVS)
def test_single_env_takes_integer_scalars(single_envs, name):
    env = single_envs[name]
    env.reset(seed=0)
    for action in (1, np.int64(3), np.int32(4), np.uint8(1), np.array(2)):
        out = env.step(action)
        assert out[4]["action"] == int(action) and type(out[4]["action"]) is int


@pytest.mark.parametrize("backend", ["batch", "highway"])
@pytest.mark.parametrize("actions, message", [
    (np.ones(N + 1, dtype=int), f"actions must have shape ({N},) (one per env, num_envs={N}), "
                                f"got shape ({N + 1},): [1, 1, 1, 1]"),
    (np.ones(N - 1, dtype=int), f"got shape ({N - 1},): [1, 1]"),
    (np.ones((1, N), dtype=int), f"got shape (1, {N}): [[1, 1, 1]]"),
    (1, "got shape (): 1"), (None, "got shape (): None"),
    (np.array([1, 5, 1]), f"actions[1] = 5 is not one of {ALLOWED}"),
    (np.array([-1, -2, 1]), f"actions[0] = -1 is not one of {ALLOWED} (2 bad actions)"),
    (np.array([1.0, 1.5, 1.0]), f"actions must be integers in {ALLOWED}, got dtype float64: "
                                "[1.0, 1.5, 1.0]"),
    (np.array([True, False, True]), "got dtype bool"),
    (["1", "1", "1"], "got dtype <U1"),
])
def test_vector_env_bad_actions(vector_envs, backend, actions, message):
    env = vector_envs[backend]
    env.reset(seed=0)
    before = env.interaction_state()
    with pytest.raises(ValueError, match=re.escape(message)):
        env.step(actions)
    after = env.interaction_state()  # refused before any env moved
    for key, value in before.items():
        np.testing.assert_array_equal(after[key], value)


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_vector_env_takes_integer_sequences(vector_envs, backend):
    env = vector_envs[backend]
    env.reset(seed=0)
    for actions in ([1, 3, 4], (0, 1, 2), np.array([1, 1, 1], dtype=np.int32)):
        info = env.step(actions)[4]
        if "final_info" not in info:
            assert info["action"].tolist() == list(actions)
