"""The intention variable I: its states and the parsing of label columns."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: States of I, in pyAgrum index order: index 0 = passing (I = 0), 1 = yielding (I = 1),
#: as in the paper (Sec. IV-B: "I = 1 represents a yielding intention").
CLASSES: tuple[str, str] = ("passing", "yielding")

_TEXT = {"passing": 0, "pass": 0, "p": 0, "yielding": 1, "yield": 1, "y": 1}


def parse_labels(labels: ArrayLike, source: str = "labels") -> np.ndarray:
    """Labels as int8 (1 = yielding, 0 = passing).

    Accepts 0/1 (ints, floats, bools) or the words yielding/yield/y and passing/pass/p
    (any case).

    Raises:
        ValueError: any other value, naming ``source`` and the offending values.
    """
    arr = np.asarray(labels)
    if arr.dtype.kind in "biuf":
        num = arr.astype(np.float64)
        bad = ~np.isin(num, (0.0, 1.0))
        if bad.any():
            raise ValueError(f"{source}: labels must be 0/1 or yielding/passing, "
                             f"got {sorted(set(arr[bad].tolist()))[:5]}")
        return num.astype(np.int8)
    out = np.empty(arr.shape, dtype=np.int8)
    bad_values: set[str] = set()
    for i, v in enumerate(arr.ravel()):
        key = str(v).strip().lower()
        if key in ("0", "1"):
            out.flat[i] = int(key)
        elif key in _TEXT:
            out.flat[i] = _TEXT[key]
        else:
            bad_values.add(str(v))
    if bad_values:
        raise ValueError(f"{source}: labels must be 0/1 or yielding/passing, "
                         f"got {sorted(bad_values)[:5]}")
    return out
