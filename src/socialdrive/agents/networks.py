"""The networks every method shares: an MLP trunk, a Q head (plain or dueling), an actor-critic."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int | None = None) -> nn.Sequential:
    """ReLU MLP; without `out_dim` it ends at the last hidden layer."""
    layers: list[nn.Module] = []
    d = in_dim
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU()]
        d = h
    if out_dim is not None:
        layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


class QNetwork(nn.Module):
    """Q(s, .) from a flat observation; `dueling` splits the last layer into V(s) and A(s, .).

    Dueling (Wang et al. 2016): Q = V + A - mean(A), the same trunk and the same number of
    hidden layers as the plain network.
    """

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int], dueling: bool = False):
        super().__init__()
        self.dueling = dueling
        self.trunk = mlp(obs_dim, hidden)
        last = hidden[-1]
        if dueling:
            self.value = nn.Linear(last, 1)
            self.advantage = nn.Linear(last, n_actions)
        else:
            self.head = nn.Linear(last, n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        z = self.trunk(obs)
        if not self.dueling:
            return self.head(z)
        a = self.advantage(z)
        return self.value(z) + a - a.mean(dim=-1, keepdim=True)


class ActorCritic(nn.Module):
    """Separate actor (logits) and critic (V) MLPs, each with the DQN's hidden sizes."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int]):
        super().__init__()
        self.actor = mlp(obs_dim, hidden, n_actions)
        self.critic = mlp(obs_dim, hidden, 1)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.actor(obs), self.critic(obs).squeeze(-1)
