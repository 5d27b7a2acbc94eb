"""Table I's hyperparameters, and every training choice the paper leaves open, in one place.

All methods (DQN, Double DQN, Dueling DQN, D3QN, DQN-YI, A2C) read the same `Hyperparams`;
the values the paper does not give are decided here once, for all alike (docs/DESIGN.md,
section "Agents").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Hyperparams:
    # ---- Table I of the paper
    gamma: float = 0.9
    buffer_size: int = 2000
    batch_size: int = 32
    learning_rate: float = 1e-3
    epsilon: float = 0.1
    target_update: int = 1000  # gradient updates between target-network copies
    # ---- open in the paper: decided once for every method
    hidden: tuple[int, ...] = (256, 256)
    learning_starts: int = 200  # transitions collected with uniformly random actions first
    updates_per_transition: float = 1.0  # one gradient step per environment transition
    max_grad_norm: float = 10.0
    loss: str = "mse"  # the paper's eq. (18): squared TD error
    # ---- A2C only (same network size, gamma and learning rate as the DQNs)
    a2c_n_steps: int = 5
    a2c_ent_coef: float = 0.01
    a2c_vf_coef: float = 0.5
    a2c_max_grad_norm: float = 0.5
    extra: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes: Any) -> Hyperparams:
        """A copy with some fields changed (validated); an unknown name is a ValueError."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ValueError(f"unknown hyperparameter(s) {unknown}; known: {sorted(names)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        d.pop("extra")
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<hyperparams>") -> Hyperparams:
        if not isinstance(data, dict):
            raise ValueError(f"{source}: hyperparameters must be a mapping, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{source}: unknown hyperparameter(s) {unknown}")
        data = dict(data)
        if "hidden" in data:
            data["hidden"] = tuple(data["hidden"])
        return cls(**data)



_POSITIVE_INT = ("buffer_size", "batch_size", "target_update", "a2c_n_steps")
_NONNEG_INT = ("learning_starts",)
_LOSSES = ("mse", "huber")


def validate(h: Hyperparams) -> None:
    """Raise ValueError naming the first bad field."""
    def bad(name: str, why: str) -> ValueError:
        return ValueError(f"hyperparameter {name}={getattr(h, name)!r}: {why}")

    if not 0.0 <= h.gamma < 1.0:
        raise bad("gamma", "must be in [0, 1)")
    for name in _POSITIVE_INT:
        v = getattr(h, name)
        if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
            raise bad(name, "must be a positive integer")
    for name in _NONNEG_INT:
        v = getattr(h, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise bad(name, "must be a non-negative integer")
    if h.batch_size > h.buffer_size:
        raise bad("batch_size", f"exceeds buffer_size={h.buffer_size}")
    if not h.learning_rate > 0:
        raise bad("learning_rate", "must be > 0")
    if not 0.0 <= h.epsilon <= 1.0:
        raise bad("epsilon", "must be in [0, 1]")
    if not h.updates_per_transition > 0:
        raise bad("updates_per_transition", "must be > 0")
    if not h.hidden or any(isinstance(n, bool) or not isinstance(n, int) or n <= 0
                           for n in h.hidden):
        raise bad("hidden", "must be a non-empty sequence of positive integers")
    if h.loss not in _LOSSES:
        raise bad("loss", f"must be one of {_LOSSES}")
    for name in ("max_grad_norm", "a2c_max_grad_norm"):
        if not getattr(h, name) > 0:
            raise bad(name, "must be > 0")
    for name in ("a2c_ent_coef", "a2c_vf_coef"):
        if not getattr(h, name) >= 0:
            raise bad(name, "must be >= 0")


#: the paper's Table I with this project's choices for what it leaves open
TABLE_I = Hyperparams()
