"""Declared bounds of settings: the one mechanism that validates the env config, `Hyperparams`,
`TrainSettings`, `EvalSettings` and `ReproduceSettings` at the edge.

A setting declares its `Bound` (an integer or a finite number, with optional lower and upper
ends, each inclusive or not); `check_bounds` raises a ValueError naming the key, the value and
what is allowed, e.g. ``setting episodes=0: must be an integer >= 1``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from socialdrive.text import shown


@dataclass(frozen=True)
class Bound:
    kind: str  # "integer" or "number"
    lo: float | None = None
    hi: float | None = None
    lo_incl: bool = True
    hi_incl: bool = True

    def admits(self, v: Any) -> bool:
        # numbers.Integral / Real: Python and numpy numbers alike (bools are refused)
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            return False
        if self.kind == "integer" and not isinstance(v, numbers.Integral):
            return False
        if not math.isfinite(v):
            return False
        if self.lo is not None and not (v >= self.lo if self.lo_incl else v > self.lo):
            return False
        return self.hi is None or (v <= self.hi if self.hi_incl else v < self.hi)

    def interval(self) -> str:
        """``[lo, hi]`` with its ends open or closed (both ends bounded)."""
        return (f"{'[' if self.lo_incl else '('}{self.lo}, {self.hi}"
                f"{']' if self.hi_incl else ')'}")

    def allowed(self) -> str:
        what = "an integer" if self.kind == "integer" else "a finite number"
        if self.lo is not None and self.hi is not None:
            return f"{what} in {self.interval()}"
        if self.lo is not None:
            return f"{what} {'>=' if self.lo_incl else '>'} {self.lo}"
        if self.hi is not None:
            return f"{what} {'<=' if self.hi_incl else '<'} {self.hi}"
        return what


def integer(lo: float | None = None, hi: float | None = None, lo_incl: bool = True,
            hi_incl: bool = True) -> Bound:
    return Bound("integer", lo, hi, lo_incl, hi_incl)


def number(lo: float | None = None, hi: float | None = None, lo_incl: bool = True,
           hi_incl: bool = True) -> Bound:
    return Bound("number", lo, hi, lo_incl, hi_incl)


#: the common case: counts (episodes, envs, jobs, ...)
POSITIVE_INTEGER = integer(1)


def check_bounds(values: Any, bounds: Mapping[str, Bound], what: str = "setting") -> None:
    """Raise ValueError naming the first value out of its bound (`values`: a mapping or an
    object whose attributes are the keys): ``{what} {key}={value}: must be {allowed}``."""
    for key, bound in bounds.items():
        v = values[key] if isinstance(values, Mapping) else getattr(values, key)
        if not bound.admits(v):
            raise ValueError(f"{what} {key}={shown(v)}: must be {bound.allowed()}")
