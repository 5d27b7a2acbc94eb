"""The AV's actions, on both backends: highway-env's DiscreteMetaAction indices, and the checks
every env applies before it steps (a ValueError naming the value and the allowed ones).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from socialdrive.text import shown

#: highway-env's DiscreteMetaAction indices (`DiscreteMetaAction.ACTIONS_ALL`), the action space of
#: every env here: `Discrete(5)`
ACTION_NAMES = ("LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER")
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(len(ACTION_NAMES))
ALLOWED_ACTIONS = (f"0..{len(ACTION_NAMES) - 1} ("
                   + ", ".join(f"{i} {name}" for i, name in enumerate(ACTION_NAMES)) + ")")


def check_action(action: Any) -> int:
    """One env's action as an int in 0..4, or ValueError naming the value and the allowed ones.

    Allowed: a Python int or a numpy integer scalar / 0-d integer array (what Gymnasium's
    `Discrete.contains` accepts), except bools.  Floats (even 1.0), None, strings and arrays of
    other shapes are refused rather than truncated by `int()` (docs/scenario.md, "Actions").
    """
    integral = (isinstance(action, int | np.integer) and not isinstance(action, bool)) or (
        isinstance(action, np.ndarray) and action.shape == ()
        and np.issubdtype(action.dtype, np.integer))
    if not integral:
        kind = (f"an array of shape {action.shape} and dtype {action.dtype}"
                if isinstance(action, np.ndarray) else f"a {type(action).__name__}")
        raise ValueError(f"action {shown(action)} is {kind}, not an integer action; "
                         f"allowed: an int in {ALLOWED_ACTIONS}")
    value = int(action)
    if not 0 <= value < len(ACTION_NAMES):
        raise ValueError(f"action {value} is not one of {ALLOWED_ACTIONS}")
    return value


def check_actions(actions: Any, num_envs: int) -> np.ndarray:
    """A vector env's actions as an int64 array (num_envs,), or ValueError naming the expected
    and the given shape, the dtype, or the first bad value and the allowed ones.

    Allowed: an integer (not bool) array or a sequence of ints, one per env, each in 0..4.
    """
    try:
        arr = np.asarray(actions)
    except (TypeError, ValueError) as err:  # ragged sequences
        raise ValueError(f"actions {actions!r} are not an array of shape ({num_envs},): {err}") from None
    if arr.shape != (num_envs,):
        raise ValueError(f"actions must have shape ({num_envs},) (one per env, num_envs={num_envs}), "
                         f"got shape {arr.shape}: {arr.tolist() if arr.size <= 20 else '...'}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"actions must be integers in {ALLOWED_ACTIONS}, got dtype {arr.dtype}: "
                         f"{arr.tolist() if arr.size <= 20 else '...'}")
    bad = np.flatnonzero((arr < 0) | (arr >= len(ACTION_NAMES)))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"actions[{i}] = {int(arr[i])} is not one of {ALLOWED_ACTIONS}"
                         + (f" ({bad.size} bad actions)" if bad.size > 1 else ""))
    return arr.astype(np.int64, copy=False)
