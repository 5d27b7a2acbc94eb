"""Values as they appear in messages: plain Python text, never ``np.float64(...)``."""

from __future__ import annotations

from typing import Any

import numpy as np


def plain_number(value: object) -> str:
    """A number for a message: ``120``, ``90.0000001``, ``-inf``; never ``np.float64(...)``
    and never rounded (``:g`` would show 90.0000001 as 90)."""
    x = float(value)  # type: ignore[arg-type]
    return str(int(x)) if x.is_integer() and abs(x) < 2**53 else repr(x)


def _python(value: Any) -> Any:
    if isinstance(value, np.ndarray) and value.ndim == 0 or isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return type(value)(_python(v) for v in value)
    if isinstance(value, dict):
        return {k: _python(v) for k, v in value.items()}
    return value


def shown(value: Any) -> str:
    """`repr(value)` with numpy scalars and 0-d arrays (also inside lists, tuples and dicts)
    as plain Python values: ``[0.5, 2]``, not ``[np.float64(0.5), np.int64(2)]``."""
    return repr(_python(value))
