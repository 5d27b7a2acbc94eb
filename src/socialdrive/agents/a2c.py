"""Advantage actor-critic (Mnih et al. 2016, synchronous), with the DQNs' network size, gamma
and learning rate.

Every `a2c_n_steps` vector steps it takes one gradient step on the n-step returns of the
rollout, bootstrapped from the critic at the rollout's end and at time-limit truncations, and
cut at true terminations. Loss: -log pi(a|s) A + vf_coef (R - V)^2 - ent_coef H(pi).
Exploration is the policy's own sampling; `act(deterministic=True)` is its argmax.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from socialdrive.agents.base import Agent
from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.networks import ActorCritic


class A2CAgent(Agent):
    algo = "a2c"

    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, hp: Hyperparams = TABLE_I,
                 seed: int = 0) -> None:
        super().__init__(obs_shape, n_actions, hp, seed)
        self.net = ActorCritic(self.obs_dim, n_actions, hp.hidden)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=hp.learning_rate, fused=True)
        self._rollout: list[tuple[np.ndarray, ...]] = []

    def _act(self, x: torch.Tensor, deterministic: bool) -> np.ndarray:
        logits, _ = self.net(x)
        if deterministic:
            return logits.argmax(dim=1).numpy()
        return self._sample(logits)

    def _sample(self, logits: torch.Tensor) -> np.ndarray:
        # numpy's generator (checkpointed with the agent) draws the categorical sample
        p = torch.softmax(logits, dim=1).numpy().astype(np.float64)
        u = self.rng.random(p.shape[0])[:, None]
        a = (np.cumsum(p, axis=1) < u).sum(axis=1)
        return np.minimum(a, self.n_actions - 1)

    def explore(self, obs) -> np.ndarray:
        x, _ = self._batch(obs)
        with torch.no_grad():
            logits, _ = self.net(x)
        return self._sample(logits)

    def observe(self, obs, actions, rewards, next_obs, terminated,
                truncated=None) -> dict[str, float]:
        n = int(np.asarray(actions).reshape(-1).shape[0])
        trunc = np.zeros(n, dtype=bool) if truncated is None else np.asarray(truncated, bool)
        self._rollout.append((
            np.asarray(obs, np.float32).reshape(n, -1), np.asarray(actions).reshape(n),
            np.asarray(rewards, np.float32).reshape(n),
            np.asarray(next_obs, np.float32).reshape(n, -1),
            np.asarray(terminated, bool).reshape(n), trunc.reshape(n)))
        self.transitions += n
        if len(self._rollout) < self.hp.a2c_n_steps:
            return {}
        return self.update()

    def returns(self, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                next_values: np.ndarray) -> np.ndarray:
        """n-step returns over a (T, n) rollout; `next_values` = V(next_obs) per step."""
        gamma = self.hp.gamma
        T = rewards.shape[0]
        out = np.zeros_like(rewards)
        running = next_values[-1]
        for t in range(T - 1, -1, -1):
            done = terminated[t] | truncated[t]
            cont = 1.0 - terminated[t].astype(np.float32)
            if t < T - 1:
                running = np.where(done, next_values[t], running)
            running = rewards[t] + gamma * cont * running
            out[t] = running
        return out

    def update(self) -> dict[str, float]:
        obs, actions, rewards, next_obs, term, trunc = (np.stack(a) for a in zip(*self._rollout,
                                                                                  strict=True))
        self._rollout = []
        T, n = actions.shape
        with torch.no_grad():
            _, v_next = self.net(torch.from_numpy(next_obs.reshape(T * n, -1)))
        R = self.returns(rewards, term, trunc, v_next.numpy().reshape(T, n))
        logits, values = self.net(torch.from_numpy(obs.reshape(T * n, -1)))
        dist = torch.distributions.Categorical(logits=logits)
        a = torch.from_numpy(actions.reshape(-1).astype(np.int64))
        R_t = torch.from_numpy(R.reshape(-1))
        adv = (R_t - values).detach()
        policy_loss = -(dist.log_prob(a) * adv).mean()
        value_loss = torch.mean((R_t - values) ** 2)
        entropy = dist.entropy().mean()
        loss = policy_loss + self.hp.a2c_vf_coef * value_loss - self.hp.a2c_ent_coef * entropy
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.hp.a2c_max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        return {"loss": float(loss.item()), "entropy": float(entropy.item())}

    # ---------------------------------------------------------------- persistence
    def _policy_state(self) -> dict[str, Any]:
        return {"net": self.net.state_dict()}

    def _load_policy_state(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["net"])

    def _training_state(self) -> dict[str, Any]:
        # a checkpoint is taken between rollouts (the training loop flushes first)
        return {"optimizer": self.optimizer.state_dict()}

    def _load_training_state(self, state: dict[str, Any]) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
        self._rollout = []
