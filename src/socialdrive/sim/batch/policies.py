"""The scripted policies of `socialdrive.sim.policies`, vectorised over N envs of a `BatchSimulator`.

The same rules and constants (tested step by step against the highway-env versions on the same
states); `random` draws from its own seeded generator (the same distribution, not the same
stream as the per-episode generators of the highway-env version).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from socialdrive.sim.batch import AV, FV, TV
from socialdrive.sim.policies import (
    ACCEPTED_DECEL,
    FASTER,
    FV_MIN_GAP,
    FV_TTC,
    IDLE,
    LANE_LEFT,
    MERGE_GAP,
    POLICIES,
    SLOWER,
)

LENGTH = 5.0  # the AV's length


def _fv_too_close(sim) -> np.ndarray:
    s = sim.s
    gap = s.x[:, FV] - s.x[:, AV] - LENGTH
    closing = s.v[:, AV] - s.v[:, FV]
    ttc = gap / np.where(closing > 0, closing, 1.0)
    return (gap < FV_MIN_GAP) | ((closing > 0) & (ttc < FV_TTC))


def keep_policy(sim, obs=None) -> np.ndarray:
    return np.where(_fv_too_close(sim), SLOWER, IDLE)


def merge_policy(sim, obs=None) -> np.ndarray:
    s = sim.s
    av_x, tv_x, av_v, tv_v = s.x[:, AV], s.x[:, TV], s.v[:, AV], s.v[:, TV]
    changing = s.target_lane[:, AV] != sim.start_lane
    hold = np.where((av_v < 29.5) & (tv_x < av_x), FASTER, IDLE)
    dx = tv_x - av_x
    dv = tv_v - av_v
    gap = np.abs(dx) - LENGTH
    slack = np.maximum(gap - MERGE_GAP, 1e-6)
    in_front_ok = (dx < 0) & (gap >= MERGE_GAP) & ((dv <= 0) | (dv * dv / (2 * slack) <= ACCEPTED_DECEL))
    behind_ok = (dx > 0) & (gap >= MERGE_GAP) & (dv >= 0)
    wait = np.where(_fv_too_close(sim), SLOWER, IDLE)
    return np.where(changing, hold, np.where(in_front_ok | behind_ok, LANE_LEFT, wait))


def random_policy_factory(seed: int | None) -> Callable:
    rng = np.random.default_rng(seed)

    def random_policy(sim, obs=None) -> np.ndarray:
        return rng.integers(5, size=sim.n)

    return random_policy


def make_batch_policy(name: str, seed: int | None = None) -> Callable:
    """The vectorised scripted policy `name`: policy(simulator, obs) -> actions (N,)."""
    if name == "merge":
        return merge_policy
    if name == "keep":
        return keep_policy
    if name == "random":
        return random_policy_factory(seed)
    raise ValueError(f"unknown policy {name!r}; allowed: {list(POLICIES)}")
