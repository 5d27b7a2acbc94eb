"""The interface every agent offers, so that training and evaluation do not care which one runs.

* ``act(obs, deterministic=True)``: actions for a batch of observations (or one observation),
* ``explore(obs)``: training-time actions (epsilon-greedy, or sampled from the policy),
* ``observe(obs, actions, rewards, next_obs, terminated, truncated)``: learn from a batch of
  transitions (``next_obs`` is the real final observation where an episode ended),
* ``save(path)`` / ``load_policy(payload)``: the policy (``socialdrive.agents.load_agent``
  rebuilds an agent from a file); ``checkpoint`` / ``restore``: everything needed to resume
  training (networks, optimiser, replay memory, random states, counters).

``check_header`` and ``load_policy`` are what code outside the class may call; the ``_``
methods are the algorithm's side of the interface.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import numpy as np
import torch

from socialdrive.agents.hyperparams import Hyperparams
from socialdrive.agents.persistence import require, save_payload
from socialdrive.text import shown


class Agent(ABC):
    algo: str = ""

    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, hp: Hyperparams,
                 seed: int = 0, **flags: Any) -> None:
        self.obs_shape = tuple(int(n) for n in obs_shape)
        self.obs_dim = int(np.prod(self.obs_shape))
        if self.obs_dim <= 0 or n_actions <= 0:
            raise ValueError(f"obs_shape and n_actions must be positive, got {obs_shape}, "
                             f"{n_actions}")
        self.n_actions, self.hp, self.seed = int(n_actions), hp, int(seed)
        self.flags = dict(flags)
        self.method: str | None = None  # the method's name (set by `make_agent`, saved in files)
        self.rng = np.random.default_rng(seed)
        torch.manual_seed(seed)
        self.transitions = 0  # environment transitions observed
        self.updates = 0  # gradient updates done

    # ---------------------------------------------------------------- acting
    def _batch(self, obs) -> tuple[torch.Tensor, bool]:
        """A (n, obs_dim) float tensor; `single` when `obs` is one observation of `obs_shape`."""
        x = np.asarray(obs, dtype=np.float32)
        single = x.shape == self.obs_shape
        if not single and x.shape[1:] != self.obs_shape:
            raise ValueError(f"observation shape {x.shape} is neither {self.obs_shape} nor a batch "
                             f"of it")
        return torch.from_numpy(x.reshape(1 if single else x.shape[0], -1)), single

    def act(self, obs, deterministic: bool = True):
        """Greedy (or sampled) actions; an int for one observation, an int array for a batch."""
        x, single = self._batch(obs)
        with torch.no_grad():
            a = self._act(x, deterministic)
        return int(a[0]) if single else a

    @abstractmethod
    def _act(self, x: torch.Tensor, deterministic: bool) -> np.ndarray: ...

    @abstractmethod
    def explore(self, obs) -> np.ndarray: ...

    @abstractmethod
    def observe(self, obs, actions, rewards, next_obs, terminated,
                truncated=None) -> dict[str, float]: ...

    # ---------------------------------------------------------------- persistence
    @abstractmethod
    def _policy_state(self) -> dict[str, Any]: ...

    @abstractmethod
    def _load_policy_state(self, state: dict[str, Any]) -> None: ...

    @abstractmethod
    def _training_state(self) -> dict[str, Any]: ...

    @abstractmethod
    def _load_training_state(self, state: dict[str, Any]) -> None: ...

    def _header(self) -> dict[str, Any]:
        header = {"algo": self.algo, "obs_shape": list(self.obs_shape),
                  "n_actions": self.n_actions, "hyperparams": self.hp.to_dict(),
                  "flags": self.flags, "seed": self.seed}
        if self.method is not None:
            header["method"] = self.method
        return header

    def save(self, path: str | os.PathLike[str]) -> Path:
        return save_payload(path, {**self._header(), "policy": self._policy_state()})

    def checkpoint(self, path: str | os.PathLike[str], extra: dict[str, Any] | None = None) -> Path:
        """Everything needed to resume training, plus the caller's `extra` (e.g. the run state)."""
        return save_payload(path, {**self._header(), "policy": self._policy_state(),
                                   "training": self._training_state(),
                                   "counters": {"transitions": self.transitions,
                                                "updates": self.updates},
                                   "rng": self.rng.bit_generator.state,
                                   "torch_rng": torch.get_rng_state(),
                                   "extra": extra or {}})

    def restore(self, data: dict[str, Any], path: str = "<checkpoint>") -> dict[str, Any]:
        """Load a `checkpoint` payload into this agent; returns its `extra`."""
        self.check_header(data, path)
        self._load_policy_state(require(data, "policy", path))
        self._load_training_state(require(data, "training", path))
        counters = require(data, "counters", path)
        self.transitions, self.updates = int(counters["transitions"]), int(counters["updates"])
        self.rng.bit_generator.state = require(data, "rng", path)
        torch.set_rng_state(require(data, "torch_rng", path))
        return dict(data.get("extra", {}))

    def load_policy(self, data: dict[str, Any], path: str = "<policy>") -> None:
        """Load the policy of a `save` (or `checkpoint`) payload into this agent, after
        `check_header`; the agent's `method` becomes the one recorded in the payload (None
        in older files, which record none).

        Raises:
            ValueError: naming `path`, when the header does not match this agent, or the
                policy lacks or does not fit its tensors.
        """
        self.check_header(data, path)
        saved = data.get("method")
        self.method = saved if isinstance(saved, str) else None
        try:
            self._load_policy_state(require(data, "policy", path))
        except (RuntimeError, KeyError) as exc:
            raise ValueError(f"{path}: the policy does not fit its header ({exc})") from exc

    def check_header(self, data: dict[str, Any], path: str) -> None:
        """ValueError naming `path` unless the payload's algorithm, observation shape and
        number of actions are this agent's."""
        mine = {"algo": self.algo, "obs_shape": list(self.obs_shape), "n_actions": self.n_actions}
        for key, want in mine.items():
            got = require(data, key, path)
            if (list(got) if key == "obs_shape" else got) != want:
                raise ValueError(f"{path}: {key}={shown(data[key])} does not match this agent's "
                                 f"{shown(want)}")
