"""One DQN; Double DQN, Dueling DQN and D3QN are its flags, not copies.

* ``double``: the TD target's next action is chosen by the online network and valued by the
  target network (van Hasselt et al. 2016) instead of the target network's own max.
* ``dueling``: the Q network splits into V(s) + A(s, a) - mean A (Wang et al. 2016).

Learning follows Table I (`socialdrive.agents.hyperparams`): replay memory 2000, batch 32,
gamma 0.9, Adam at 1e-3, epsilon-greedy at 0.1 after `learning_starts` uniformly random
transitions, one gradient update per transition, target copy every 1000 updates, the paper's
squared TD error (eq. 18).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from socialdrive.agents.base import Agent
from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.networks import QNetwork
from socialdrive.agents.replay import ReplayBuffer


class DQNAgent(Agent):
    algo = "dqn"

    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, hp: Hyperparams = TABLE_I,
                 seed: int = 0, double: bool = False, dueling: bool = False) -> None:
        super().__init__(obs_shape, n_actions, hp, seed, double=bool(double),
                         dueling=bool(dueling))
        self.double, self.dueling = bool(double), bool(dueling)
        self.q = QNetwork(self.obs_dim, n_actions, hp.hidden, dueling=self.dueling)
        self.q_target = QNetwork(self.obs_dim, n_actions, hp.hidden, dueling=self.dueling)
        self.q_target.load_state_dict(self.q.state_dict())
        self.q_target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.q.parameters(), lr=hp.learning_rate, fused=True)
        self.buffer = ReplayBuffer(hp.buffer_size, self.obs_dim)

    # ---------------------------------------------------------------- acting
    def _act(self, x: torch.Tensor, deterministic: bool) -> np.ndarray:
        greedy = self.q(x).argmax(dim=1).numpy()
        if deterministic:
            return greedy
        return self._epsilon_greedy(greedy, self.hp.epsilon)

    def _epsilon_greedy(self, greedy: np.ndarray, eps: float) -> np.ndarray:
        explore = self.rng.random(greedy.shape[0]) < eps
        random_actions = self.rng.integers(0, self.n_actions, size=greedy.shape[0])
        return np.where(explore, random_actions, greedy)

    @property
    def exploring_uniformly(self) -> bool:
        return self.transitions < self.hp.learning_starts

    def explore(self, obs) -> np.ndarray:
        x, _ = self._batch(obs)
        if self.exploring_uniformly:
            return self.rng.integers(0, self.n_actions, size=x.shape[0])
        with torch.no_grad():
            greedy = self.q(x).argmax(dim=1).numpy()
        return self._epsilon_greedy(greedy, self.hp.epsilon)

    # ---------------------------------------------------------------- learning
    def observe(self, obs, actions, rewards, next_obs, terminated,
                truncated=None) -> dict[str, float]:
        """Store n transitions; then as many updates as keep updates/transitions at Table I's 1."""
        n = int(np.asarray(actions).reshape(-1).shape[0])
        self.buffer.add(obs, actions, rewards, next_obs, terminated)
        self.transitions += n
        if self.transitions < self.hp.learning_starts or len(self.buffer) < self.hp.batch_size:
            return {}
        due = int((self.transitions - self.hp.learning_starts) * self.hp.updates_per_transition)
        losses = []
        while self.updates < due:
            losses.append(self.update())
        return {"loss": float(np.mean(losses))} if losses else {}

    def td_target(self, rewards: torch.Tensor, next_obs: torch.Tensor,
                  terminated: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            q_next_target = self.q_target(next_obs)
            if self.double:
                a_next = self.q(next_obs).argmax(dim=1, keepdim=True)
                q_next = q_next_target.gather(1, a_next).squeeze(1)
            else:
                q_next = q_next_target.max(dim=1).values
            return rewards + self.hp.gamma * (1.0 - terminated) * q_next

    def td_loss(self, obs: torch.Tensor, actions: torch.Tensor, rewards: torch.Tensor,
                next_obs: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
        """The TD loss of a batch (eq. 18 with `loss="mse"`): what `update` differentiates."""
        y = self.td_target(rewards, next_obs, terminated)
        q = self.q(obs).gather(1, actions.unsqueeze(1)).squeeze(1)
        return F.mse_loss(q, y) if self.hp.loss == "mse" else F.smooth_l1_loss(q, y)

    def update(self) -> float:
        batch = self.buffer.sample(self.hp.batch_size, self.rng)
        loss = self.td_loss(*batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.q.parameters(), self.hp.max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        if self.updates % self.hp.target_update == 0:
            self.q_target.load_state_dict(self.q.state_dict())
        return float(loss.item())

    # ---------------------------------------------------------------- persistence
    def _policy_state(self) -> dict[str, Any]:
        return {"q": self.q.state_dict()}

    def _load_policy_state(self, state: dict[str, Any]) -> None:
        self.q.load_state_dict(state["q"])

    def _training_state(self) -> dict[str, Any]:
        return {"q_target": self.q_target.state_dict(), "optimizer": self.optimizer.state_dict(),
                "buffer": self.buffer.state_dict()}

    def _load_training_state(self, state: dict[str, Any]) -> None:
        self.q_target.load_state_dict(state["q_target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.buffer.load_state_dict(state["buffer"])
