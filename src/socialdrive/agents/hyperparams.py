"""Table I's hyperparameters, and every training choice the paper leaves open, in one place.

All methods (DQN, Double DQN, Dueling DQN, D3QN, DQN-YI, A2C) read the same `Hyperparams`;
the values the paper does not give are decided here once, for all alike (docs/agents.md,
"Table I and what it leaves open").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from socialdrive.bounds import Bound, check_bounds, integer, number
from socialdrive.text import shown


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
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<hyperparams>") -> Hyperparams:
        if not isinstance(data, dict):
            raise ValueError(f"{source}: hyperparameters must be a mapping, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{source}: unknown hyperparameter(s) {unknown}")
        data = dict(data)
        if "hidden" in data:
            data["hidden"] = hidden_tuple(data["hidden"], source)
        try:
            return cls(**data)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from exc


def hidden_tuple(value: Any, source: str | None = None) -> tuple[Any, ...]:
    """`hidden` as given in JSON (a list) as the tuple the dataclass holds; ValueError if not a list."""
    if not isinstance(value, list | tuple):
        raise ValueError(f"{source + ': ' if source else ''}hyperparameter hidden={shown(value)}: must "
                         f"be a non-empty list of positive integers, e.g. [256, 256]")
    return tuple(value)


#: every field's type and range, checked by `validate` (the message names the field, the
#: value and what is allowed)
_RANGES: dict[str, Bound] = {
    "gamma": number(0.0, 1.0, hi_incl=False),
    "buffer_size": integer(1),
    "batch_size": integer(1),
    "learning_rate": number(0.0, lo_incl=False),
    "epsilon": number(0.0, 1.0),
    "target_update": integer(1),
    "learning_starts": integer(0),
    "updates_per_transition": number(0.0, lo_incl=False),
    "max_grad_norm": number(0.0, lo_incl=False),
    "a2c_n_steps": integer(1),
    "a2c_ent_coef": number(0.0),
    "a2c_vf_coef": number(0.0),
    "a2c_max_grad_norm": number(0.0, lo_incl=False),
}
_LOSSES = ("mse", "huber")


def validate(h: Hyperparams) -> None:
    """Raise ValueError naming the first bad field, its value and what is allowed."""
    def bad(name: str, why: str) -> ValueError:
        v = getattr(h, name)
        return ValueError(f"hyperparameter {name}={shown(v)}: {why}")

    check_bounds(h, _RANGES, "hyperparameter")
    if h.batch_size > h.buffer_size:
        raise bad("batch_size", f"exceeds buffer_size={h.buffer_size}")
    if not isinstance(h.hidden, tuple | list) or not h.hidden or any(
            isinstance(n, bool) or not isinstance(n, int) or n <= 0 for n in h.hidden):
        raise bad("hidden", "must be a non-empty list of positive integers, e.g. [256, 256]")
    if not isinstance(h.loss, str) or h.loss not in _LOSSES:
        raise bad("loss", f"must be one of {_LOSSES}")


#: the paper's Table I with this project's choices for what it leaves open
TABLE_I = Hyperparams()
