"""One seed per env: a vector env of 8 + 8 envs seeded [s, .., s + 7, t, .., t + 7] plays exactly
what two vector envs of 8 seeded s and t play (the ground of training several seeds in one
process), episode resets and observation noise included."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.agents.methods import get_method
from socialdrive.runs.envs import make_method_env
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.noise import env_seeds

CONFIG = {"preset": "interactive", "obs_noise_position": 0.5, "obs_noise_speed": 0.2,
          "duration": 6}


def test_env_seeds_by_hand():
    assert env_seeds(10, 3) == [10, 11, 12]
    assert env_seeds([7, 3, 9], 3) == [7, 3, 9]
    assert env_seeds(None, 2) == [None, None]
    for bad in ([1, 2], [1, 2, "x"], [True, 1, 2]):
        with pytest.raises(ValueError, match="one per env"):
            env_seeds(bad, 3)


@pytest.mark.parametrize("make", [
    lambda n: BatchVectorEnv(n, CONFIG),
    lambda n: make_method_env(get_method("DQN-YI"), n, "batch", CONFIG),
], ids=["batch", "DQN-YI's observation"])
def test_a_merged_vector_env_plays_what_two_separate_ones_play(make):
    a, b, merged = make(8), make(8), make(16)
    s, t = 1234, 98765
    obs_a, _ = a.reset(seed=s)
    obs_b, _ = b.reset(seed=t)
    obs_m, _ = merged.reset(seed=[*range(s, s + 8), *range(t, t + 8)])
    np.testing.assert_array_equal(obs_m, np.concatenate([obs_a, obs_b]))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(30):  # 15 s of 6-s episodes: every env resets at least twice
        act = rng.integers(0, 5, size=16)
        ra, rb, rm = a.step(act[:8]), b.step(act[8:]), merged.step(act)
        for k in range(4):  # obs, reward, terminated, truncated
            np.testing.assert_array_equal(rm[k], np.concatenate([ra[k], rb[k]]))
        resets += int(np.count_nonzero(rm[2] | rm[3]))
    assert resets >= 32
    obs_m2, _ = merged.reset(seed=[*range(s + 1, s + 9), *range(t, t + 8)])
    assert not np.array_equal(obs_m2[:8], obs_a)  # the seeds are read, not ignored


def test_a_wrong_seed_list_is_refused():
    env = BatchVectorEnv(4, CONFIG)
    with pytest.raises(ValueError, match="a list of 4 ints"):
        env.reset(seed=[1, 2, 3])
