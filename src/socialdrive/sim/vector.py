"""`make_vec`: N lane-change envs behind Gymnasium's VectorEnv API, on either backend.

* ``backend="batch"``: `socialdrive.sim.batch.vector_env.BatchVectorEnv` (numpy, fast).
* ``backend="highway"``: `HighwayVectorEnv`, a `SyncVectorEnv` of `LaneChangeEnv` (the reference).

Both autoreset in SAME_STEP mode, give the same info keys and dtypes (`info["action"]` is -1 after a
reset on both; `info["interaction"]` holds `interaction_state()` of the step, and of the
last step under `final_info`), and offer `interaction_state()`: float64 arrays (num_envs,) named av_x_prev, av_x,
tv_x_prev, tv_x, av_v, tv_v, av_a, tv_a (the x of the last two simulation frames, 0.1 s apart,
and the current speed and acceleration, as `LaneChangeEnv.frame_log()` records them).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from socialdrive.text import shown

BACKENDS = ("batch", "highway")
INTERACTION_KEYS = ("av_x_prev", "av_x", "tv_x_prev", "tv_x", "av_v", "tv_v", "av_a", "tv_a")

#: highway-env's DiscreteMetaAction indices (`DiscreteMetaAction.ACTIONS_ALL`), the action space of
#: every env here: `Discrete(5)`
ACTION_NAMES = ("LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER")
ALLOWED_ACTIONS = (f"0..{len(ACTION_NAMES) - 1} ("
                   + ", ".join(f"{i} {name}" for i, name in enumerate(ACTION_NAMES)) + ")")


def check_action(action: Any) -> int:
    """One env's action as an int in 0..4, or ValueError naming the value and the allowed ones.

    Allowed: a Python int or a numpy integer scalar / 0-d integer array (what Gymnasium's
    `Discrete.contains` accepts), except bools.  Floats (even 1.0), None, strings and arrays of
    other shapes are refused rather than truncated by `int()` (docs/DESIGN.md, "Issue 9: actions").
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


class HighwayVectorEnv(SyncVectorEnv):
    """`SyncVectorEnv` of `LaneChangeEnv`s (SAME_STEP autoreset) with `interaction_state()`."""

    def __init__(self, num_envs: int, config: Mapping[str, Any] | None = None,
                 seed: int | None = None, render_mode: str | None = None) -> None:
        import socialdrive  # noqa: F401  (registers the env)
        from socialdrive.sim.env import ENV_ID

        config = dict(config or {})
        super().__init__([lambda: gym.make(ENV_ID, config=config, render_mode=render_mode)
                          for _ in range(num_envs)], autoreset_mode=AutoresetMode.SAME_STEP)
        self._first_seed = seed

    def reset(self, *, seed=None, options=None):
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        return super().reset(seed=seed, options=options)

    def step(self, actions):
        # checked before any env steps (SyncVectorEnv's zip would step some envs, then fail)
        return super().step(check_actions(actions, self.num_envs))

    def interaction_state(self) -> dict[str, np.ndarray]:
        """Each env's `LaneChangeEnv.interaction_state()` (its last two trace rows), stacked."""
        states = [env.unwrapped.interaction_state() for env in self.envs]
        return {k: np.array([st[k] for st in states], dtype=np.float64) for k in INTERACTION_KEYS}


def make_vec(num_envs: int, backend: str = "batch", config: Mapping[str, Any] | None = None,
             seed: int | None = None, render_mode: str | None = None) -> gym.vector.VectorEnv:
    """`num_envs` lane-change envs on `backend`; `seed` seeds the first reset (env i: seed + i,
    each env then draws its episodes from its own stream, on both backends). `render_mode`:
    highway only (the batch backend does not render)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    if backend == "batch":
        from socialdrive.sim.batch.vector_env import BatchVectorEnv

        if render_mode is not None:
            raise ValueError("the batch backend does not render: use backend='highway'")
        return BatchVectorEnv(int(num_envs), config, seed=seed)
    if backend == "highway":
        return HighwayVectorEnv(int(num_envs), config, seed=seed, render_mode=render_mode)
    raise ValueError(f"unknown backend {backend!r}; allowed: {list(BACKENDS)}")
