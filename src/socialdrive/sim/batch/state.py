"""The state of N scenarios: per-vehicle arrays of shape (N, V), per-TV arrays of shape (N, k)
and per-env arrays of shape (N,); V = 2 + k vehicles (the AV, the FV, then the k = tv_count TVs)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from socialdrive.sim.constants import MAX_SPEED as VEHICLE_MAX_SPEED
from socialdrive.sim.constants import TV_MAX_SPEED


def max_speeds(tv_count: int = 1) -> np.ndarray:
    """(V,) Vehicle.MAX_SPEED of the AV and the FV, TargetVehicle.MAX_SPEED of each TV."""
    return np.array([VEHICLE_MAX_SPEED, VEHICLE_MAX_SPEED] + [TV_MAX_SPEED] * tv_count)


#: the speed caps of one TV's scenario (the AV, the FV, the TV)
MAX_SPEED = max_speeds(1)


@dataclass
class BatchState:
    # vehicles (N, V)
    x: np.ndarray
    y: np.ndarray
    h: np.ndarray  # heading, rad
    v: np.ndarray  # speed, m/s
    lane: np.ndarray  # current (closest) lane, int
    target_lane: np.ndarray
    target_speed: np.ndarray
    steer: np.ndarray  # the action last applied (after clip_actions)
    acc: np.ndarray
    crashed: np.ndarray
    impact: np.ndarray  # (N, V, 2), pending collision translation
    has_impact: np.ndarray
    timer: np.ndarray  # MOBIL timer (FV, TVs)
    delta: np.ndarray  # IDM exponent (FV, TVs)
    x_prev: np.ndarray  # x at the previous simulation frame
    v_start: np.ndarray  # speed at the episode's first frame (RES's desired-speed stand-in)
    cos_h: np.ndarray  # cos and sin of the heading (the vehicles' direction), kept with h
    sin_h: np.ndarray
    # the AV
    speed_index: np.ndarray
    # the TVs' perception delays, (N, k) each
    delay_frames: np.ndarray
    #: (N, B, k, 4) ring buffers of B percepts (need, dx, dv, AV is the TV's leader), one per TV
    percepts: np.ndarray
    percept_count: np.ndarray
    need: np.ndarray
    # episode
    steps: np.ndarray  # simulation frames so far
    time: np.ndarray  # s, policy steps / policy_frequency
    lane_change_completed: np.ndarray
    x_start: np.ndarray
    rows: np.ndarray  # arange(N)

    @classmethod
    def empty(cls, n: int, buffer: int, tv_count: int = 1) -> BatchState:
        k = tv_count
        size = 2 + k
        f = lambda: np.zeros((n, size))  # noqa: E731
        i = lambda: np.zeros((n, size), dtype=np.int64)  # noqa: E731
        b = lambda: np.zeros((n, size), dtype=bool)  # noqa: E731
        return cls(
            x=f(), y=f(), h=f(), v=f(), lane=i(), target_lane=i(), target_speed=f(), steer=f(),
            acc=f(), crashed=b(), impact=np.zeros((n, size, 2)), has_impact=b(), timer=f(),
            delta=f(), x_prev=f(), v_start=f(), cos_h=f(), sin_h=f(), speed_index=np.zeros(n, dtype=np.int64),
            delay_frames=np.zeros((n, k), dtype=np.int64), percepts=np.zeros((n, buffer, k, 4)),
            percept_count=np.zeros((n, k), dtype=np.int64), need=np.zeros((n, k)),
            steps=np.zeros(n, dtype=np.int64),
            time=np.zeros(n), lane_change_completed=np.zeros(n, dtype=bool), x_start=np.zeros(n),
            rows=np.arange(n),
        )

    def grow_buffer(self, size: int) -> None:
        """Make room for a longer perception delay, keeping every env's stored percepts."""
        n, old, k, width = self.percepts.shape
        if size <= old:
            return
        grown = np.zeros((n, size, k, width))
        for back in range(1, old + 1):  # the percept appended `back` frames ago
            count = self.percept_count - back
            r, j = np.nonzero(count >= 0)
            c = count[r, j]
            grown[r, c % size, j] = self.percepts[r, c % old, j]
        self.percepts = grown


__all__ = ["MAX_SPEED", "BatchState", "max_speeds"]
