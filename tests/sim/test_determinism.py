"""The same seed gives the same episode, bit for bit."""

from __future__ import annotations

import numpy as np

from socialdrive.sim.highway.policies import make_policy
from tests.sim.helpers import make_env


def _episode(seed):
    env = make_env()
    obs, info = env.reset(seed=seed)
    policy = make_policy("random", seed=seed)
    observations, rewards = [obs], []
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(policy(env.unwrapped, obs))
        observations.append(obs)
        rewards.append(r)
        done = term or trunc
    return np.array(observations), np.array(rewards), env.unwrapped.trace, env.unwrapped.scenario


def test_same_seed_same_episode():
    a, b = _episode(7), _episode(7)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2] and a[3] == b[3]


def test_other_seed_other_episode():
    assert _episode(7)[3] != _episode(8)[3]
