"""The state of N scenarios: per-vehicle arrays of shape (N, 3) and per-env arrays of shape (N,)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from socialdrive.sim.constants import MAX_SPEED as VEHICLE_MAX_SPEED
from socialdrive.sim.constants import TV_MAX_SPEED

#: Vehicle.MAX_SPEED of the AV and the FV, TargetVehicle.MAX_SPEED of the TV
MAX_SPEED = np.array([VEHICLE_MAX_SPEED, VEHICLE_MAX_SPEED, TV_MAX_SPEED])


@dataclass
class BatchState:
    # vehicles (N, 3)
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
    impact: np.ndarray  # (N, 3, 2), pending collision translation
    has_impact: np.ndarray
    timer: np.ndarray  # MOBIL timer (FV, TV)
    delta: np.ndarray  # IDM exponent (FV, TV)
    x_prev: np.ndarray  # x at the previous simulation frame
    cos_h: np.ndarray  # cos and sin of the heading (the vehicles' direction), kept with h
    sin_h: np.ndarray
    # the AV
    speed_index: np.ndarray
    # the TV's perception delay
    delay_frames: np.ndarray
    percepts: np.ndarray  # (N, B, 4) ring buffer of (need, dx, dv, AV is the TV's leader)
    percept_count: np.ndarray
    need: np.ndarray
    # episode
    steps: np.ndarray  # simulation frames so far
    time: np.ndarray  # s, policy steps / policy_frequency
    lane_change_completed: np.ndarray
    x_start: np.ndarray
    rows: np.ndarray  # arange(N)

    @classmethod
    def empty(cls, n: int, buffer: int) -> BatchState:
        f = lambda: np.zeros((n, 3))  # noqa: E731
        i = lambda: np.zeros((n, 3), dtype=np.int64)  # noqa: E731
        b = lambda: np.zeros((n, 3), dtype=bool)  # noqa: E731
        return cls(
            x=f(), y=f(), h=f(), v=f(), lane=i(), target_lane=i(), target_speed=f(), steer=f(),
            acc=f(), crashed=b(), impact=np.zeros((n, 3, 2)), has_impact=b(), timer=f(),
            delta=f(), x_prev=f(), cos_h=f(), sin_h=f(), speed_index=np.zeros(n, dtype=np.int64),
            delay_frames=np.zeros(n, dtype=np.int64), percepts=np.zeros((n, buffer, 4)),
            percept_count=np.zeros(n, dtype=np.int64), need=np.zeros(n), steps=np.zeros(n, dtype=np.int64),
            time=np.zeros(n), lane_change_completed=np.zeros(n, dtype=bool), x_start=np.zeros(n),
            rows=np.arange(n),
        )

    def grow_buffer(self, size: int) -> None:
        """Make room for a longer perception delay, keeping every env's stored percepts."""
        old = self.percepts.shape[1]
        if size <= old:
            return
        grown = np.zeros((self.percepts.shape[0], size, self.percepts.shape[2]))
        for back in range(1, old + 1):  # the percept appended `back` frames ago
            k = self.percept_count - back
            ok = k >= 0
            grown[self.rows[ok], k[ok] % size] = self.percepts[self.rows[ok], k[ok] % old]
        self.percepts = grown


__all__ = ["MAX_SPEED", "BatchState"]
