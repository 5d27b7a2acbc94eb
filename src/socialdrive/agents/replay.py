"""A fixed-size circular replay memory of flat transitions (numpy, preallocated)."""

from __future__ import annotations

import numpy as np
import torch


class ReplayBuffer:
    """Holds the last `capacity` transitions (obs, action, reward, next_obs, terminated).

    `terminated` (a true end of the MDP: crash or destination) stops bootstrapping; a time-limit
    truncation does not, so it is stored as not terminated with the real final observation.
    """

    def __init__(self, capacity: int, obs_dim: int):
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, actions, rewards, next_obs, terminated) -> None:
        """Add a batch of n transitions (arrays with a leading dimension n)."""
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs.shape[1])
        n = obs.shape[0]
        idx = (self.pos + np.arange(n)) % self.capacity
        self.obs[idx] = obs
        self.next_obs[idx] = np.asarray(next_obs, dtype=np.float32).reshape(n, -1)
        self.actions[idx] = np.asarray(actions).reshape(n)
        self.rewards[idx] = np.asarray(rewards, dtype=np.float32).reshape(n)
        self.terminated[idx] = np.asarray(terminated, dtype=np.float32).reshape(n)
        self.pos = int((self.pos + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        idx = rng.integers(0, self.size, size=batch_size)
        return (torch.from_numpy(self.obs[idx]), torch.from_numpy(self.actions[idx]),
                torch.from_numpy(self.rewards[idx]), torch.from_numpy(self.next_obs[idx]),
                torch.from_numpy(self.terminated[idx]))

    def state_dict(self) -> dict:
        return {"obs": torch.from_numpy(self.obs.copy()), "next_obs": torch.from_numpy(self.next_obs.copy()),
                "actions": torch.from_numpy(self.actions.copy()),
                "rewards": torch.from_numpy(self.rewards.copy()),
                "terminated": torch.from_numpy(self.terminated.copy()),
                "pos": self.pos, "size": self.size}

    def load_state_dict(self, state: dict) -> None:
        if tuple(state["obs"].shape) != self.obs.shape:
            raise ValueError(f"replay buffer shape {tuple(state['obs'].shape)} does not match "
                             f"{self.obs.shape}")
        for name in ("obs", "next_obs", "actions", "rewards", "terminated"):
            getattr(self, name)[:] = state[name].numpy()
        self.pos, self.size = int(state["pos"]), int(state["size"])
