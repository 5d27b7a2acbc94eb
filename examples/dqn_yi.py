"""DQN-YI in one file, CleanRL-style: the whole training loop of `socialdrive train --method
DQN-YI` written out, with nothing hidden behind the package's agent classes.

The AV sees the Kinematics observation of the lane change plus P(yield) of each TV from the
paper's Bayesian network (`IntentionObservation`), and learns with DQN as Table I sets it: a
replay memory of 2000, batches of 32, gamma 0.9, Adam at 1e-3, epsilon-greedy at 0.1 after
200 uniformly random transitions, one gradient update per transition, the gradient clipped, a
target copy every 1000 updates, the squared TD error. Run it:

    python examples/dqn_yi.py --episodes 500 --preset interactive

It trains exactly what `socialdrive train --method DQN-YI --update torch` trains with the same
seed and settings (the same draws in the same order: tests/test_examples.py checks the
episodes and the weights, bit for bit); the package's trainer adds checkpoints, resume,
TensorBoard, the JAX update and groups of seeds.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

import socialdrive
from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.observations import IntentionObservation
from socialdrive.intent import load_default_model
from socialdrive.runs.train import train_env_seed
from socialdrive.sim.episode_stats import RecordEpisodes


class QNetwork(nn.Module):
    """Q(s, .): a ReLU MLP (Table I: 256 x 256)."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        layers, d = [], obs_dim
        for h in hidden:
            layers += [nn.Linear(d, h), nn.ReLU()]
            d = h
        self.trunk = nn.Sequential(*layers)
        self.head = nn.Linear(d, n_actions)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk(x))


class Replay:
    """The last `capacity` transitions, overwritten in a ring."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros(capacity, np.int64)
        self.rewards = np.zeros(capacity, np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        self.capacity, self.pos, self.size = capacity, 0, 0

    def add(self, obs, actions, rewards, next_obs, terminated) -> None:
        idx = (self.pos + np.arange(len(actions))) % self.capacity
        self.obs[idx], self.next_obs[idx] = obs, next_obs
        self.actions[idx], self.rewards[idx], self.terminated[idx] = actions, rewards, terminated
        self.pos = int((self.pos + len(actions)) % self.capacity)
        self.size = min(self.size + len(actions), self.capacity)

    def sample(self, batch: int, rng: np.random.Generator):
        idx = rng.integers(0, self.size, size=batch)
        return tuple(torch.from_numpy(a[idx]) for a in (
            self.obs, self.actions, self.rewards, self.next_obs, self.terminated))


def make_env(num_envs: int, config: dict, model: str = "sim"):
    """The batch backend's vector env with DQN-YI's observation, episodes recorded."""
    base = socialdrive.make_vec(num_envs, backend="batch", config=config)
    return RecordEpisodes(IntentionObservation(base, load_default_model(model)))


def train(seed: int = 0, episodes: int = 5000, num_envs: int = 8, config: dict | None = None,
          hp: Hyperparams = TABLE_I, log=print):
    """Train DQN-YI; returns the Q network and one row per episode (return, length, crashed,
    success)."""
    torch.set_num_threads(1)
    env = make_env(num_envs, dict(config or {}))
    obs_dim, n_actions = env.single_observation_space.shape[0], int(env.single_action_space.n)
    rng = np.random.default_rng(seed)  # exploration and replay sampling, in this order
    torch.manual_seed(seed)  # the networks' initial weights
    q = QNetwork(obs_dim, n_actions, hp.hidden)
    q_target = QNetwork(obs_dim, n_actions, hp.hidden)
    q_target.load_state_dict(q.state_dict())
    q_target.requires_grad_(False)
    optimizer = torch.optim.Adam(q.parameters(), lr=hp.learning_rate, fused=True)
    replay = Replay(hp.buffer_size, obs_dim)
    transitions = updates = 0
    rows: list[dict] = []

    obs, _ = env.reset(seed=train_env_seed(seed, 0))
    while len(rows) < episodes:
        # act: uniformly at random while the memory fills, then epsilon-greedy
        if transitions < hp.learning_starts:
            actions = rng.integers(0, n_actions, size=num_envs)
        else:
            with torch.no_grad():
                greedy = q(torch.from_numpy(obs)).argmax(dim=1).numpy()
            explore = rng.random(num_envs) < hp.epsilon
            actions = np.where(explore, rng.integers(0, n_actions, size=num_envs), greedy)
        next_obs, rewards, terminated, truncated, infos = env.step(actions)
        # an ended episode's last observation (the env has reset it): a time limit is not an
        # end of the MDP, so only a true end (crash, destination) stops the bootstrap
        real_next = next_obs.copy()
        for i in np.flatnonzero(terminated | truncated):
            real_next[i] = infos["final_obs"][i]
        replay.add(obs, actions, rewards, real_next, terminated)
        transitions += num_envs
        # learn: one update per transition past the warm-up
        if transitions >= hp.learning_starts and replay.size >= hp.batch_size:
            due = int((transitions - hp.learning_starts) * hp.updates_per_transition)
            while updates < due:
                o, a, r, o2, term = replay.sample(hp.batch_size, rng)
                with torch.no_grad():
                    y = r + hp.gamma * (1.0 - term) * q_target(o2).max(dim=1).values
                q_sa = q(o).gather(1, a.unsqueeze(1)).squeeze(1)
                loss = F.mse_loss(q_sa, y)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(q.parameters(), hp.max_grad_norm)
                optimizer.step()
                updates += 1
                if updates % hp.target_update == 0:
                    q_target.load_state_dict(q.state_dict())
        for _, outcome in env.finished:
            if len(rows) < episodes:
                rows.append({"return": outcome.episode_return, "length": outcome.steps,
                             "crashed": int(outcome.crashed), "success": int(outcome.success)})
                if len(rows) % 100 == 0:
                    recent = rows[-100:]
                    log(f"episode {len(rows)}: return {np.mean([x['return'] for x in recent]):.2f}"
                        f", success {np.mean([x['success'] for x in recent]):.0%} (last 100)")
        obs = next_obs
    env.close()
    return q, rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=5000)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--preset", default=None, help="paper (default), interactive, dense, us101")
    p.add_argument("--out", default="dqn_yi_q.pt", help="the trained Q network's state_dict")
    args = p.parse_args()
    config = {"preset": args.preset} if args.preset else {}
    q, rows = train(args.seed, args.episodes, args.num_envs, config)
    torch.save(q.state_dict(), args.out)
    last = rows[-500:]
    print(f"{len(rows)} episodes, success {np.mean([r['success'] for r in last]):.1%} over the "
          f"last {len(last)}; wrote {args.out}")


if __name__ == "__main__":
    main()
