"""`gym.make_vec("socialdrive/LaneChange-v0", num_envs=N)`: the batch backend, through the
registered vector entry point; "sync" gives N highway-env envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import socialdrive
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.constants import ENV_ID

CONFIG = {"preset": "interactive", "duration": 4}


def test_make_vec_gives_the_batch_backend_step_by_step_as_socialdrives_own():
    env = gym.make_vec(ENV_ID, num_envs=6, config=CONFIG)
    ours = socialdrive.make_vec(6, backend="batch", config=CONFIG)
    assert isinstance(env.unwrapped, BatchVectorEnv) and env.num_envs == 6
    assert env.unwrapped.spec.id == ENV_ID
    a, _ = env.reset(seed=11)
    b, _ = ours.reset(seed=11)
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(0)
    for _ in range(12):
        act = rng.integers(0, 5, size=6)
        for x, y in zip(env.step(act)[:4], ours.step(act)[:4], strict=True):
            np.testing.assert_array_equal(x, y)


def test_sync_mode_gives_highway_env_envs():
    env = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", config=CONFIG)
    assert isinstance(env, gym.vector.SyncVectorEnv)
    assert type(env.envs[0].unwrapped).__name__ == "LaneChangeEnv"
    env.close()


def test_the_batch_entry_point_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec(ENV_ID, num_envs=2, render_mode="rgb_array")
