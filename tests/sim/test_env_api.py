"""The environment honours the Gymnasium and Stable-Baselines3 contracts."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import torch
from gymnasium.utils.env_checker import check_env as gym_check_env

from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.highway.env import LaneChangeEnv
from tests.sim.helpers import make_env


def test_registered_and_spaces():
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, LaneChangeEnv)
    assert env.action_space == gym.spaces.Discrete(5)
    assert env.observation_space.shape == (3, 4)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    for key in ("crashed", "lane_change_completed", "success", "tv_intention", "speed",
                "reward_terms"):
        assert key in info


def test_gymnasium_check_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gym_check_env(LaneChangeEnv(), skip_render_check=True)


def test_sb3_check_env():
    from stable_baselines3.common.env_checker import check_env

    check_env(LaneChangeEnv(), warn=False)


def test_sb3_dqn_learns_200_steps():
    """SB3's DQN runs 200 env steps on the env, stores them, and takes its gradient steps: one
    per train_freq = 4 env steps once past learning_starts = 50 (at 52, 56, ..., 200: 38)."""
    from stable_baselines3 import DQN
    from stable_baselines3.common.logger import Logger

    env = make_env()
    model = DQN("MlpPolicy", env, learning_starts=50, seed=0, verbose=0)
    model.set_logger(Logger(folder=None, output_formats=[]))  # no /tmp/SB3-<time> folder
    before = [p.detach().clone() for p in model.q_net.parameters()]
    model.learn(200)
    assert model.num_timesteps == 200
    assert model._n_updates == 38
    buf = model.replay_buffer
    assert buf.size() == 200
    obs, rewards, actions = buf.observations[:200, 0], buf.rewards[:200, 0], buf.actions[:200, 0, 0]
    assert all(env.observation_space.contains(o) for o in obs)
    assert np.isfinite(rewards).all() and (-1.5 <= rewards).all() and (rewards <= 3.0).all()
    assert set(actions.tolist()) == set(range(5))  # exploration visited every action
    assert buf.dones[:200].sum() >= 1  # at least one episode ended inside the 200 steps
    after = list(model.q_net.parameters())
    assert all(torch.isfinite(p).all() for p in after)
    assert all(not torch.equal(a, b.detach()) for a, b in zip(before, after, strict=True))
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))


def test_tv_intention_never_in_observation():
    """The same initial state with either intention gives the same first observation."""
    fixed = dict(av_speed=30.0, fv_gap=50.0, fv_speed=25.0, tv_gap=10.0, tv_speed=41.0,
                 tv_reaction_time=0.5)
    a, _ = make_env(tv_intention="yielding", **fixed).reset(seed=5)
    b, _ = make_env(tv_intention="passing", **fixed).reset(seed=5)
    np.testing.assert_array_equal(a, b)
