"""highway-env's Kinematics observation of the AV, written once over the arrays of N envs.

Both backends call `KinematicsObserver.observe`: the batch simulator with its state arrays, the
highway-env env through `socialdrive.sim.highway.observation.FastKinematicObservation` (its
vehicles as arrays of shape (1, V), V = 2 + tv_count).  It returns exactly what highway-env's pandas
`KinematicObservation` returns for the same state and options (tests/sim/test_observation.py):
row 0 the AV (absolute); then the other vehicles within PERCEPTION_DISTANCE, nearest first along
the AV's lane (stable in road order on ties: the FV, then the TVs), relative to the AV; normalised by lmap to
[-1, 1] with highway-env's ranges, clipped, zero rows for missing vehicles; float32.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim.constants import (
    AV,
    LANE_WIDTH,
    MAX_SPEED,
    PERCEPTION_DISTANCE,
    VEHICLE_LENGTH,
)

_COLUMNS = {"presence": 0, "x": 1, "y": 2, "vx": 3, "vy": 4}


class KinematicsObserver:
    """Observations of N AVs from the config's `observation` dict (highway-env's options of
    `KinematicObservation`: features, vehicles_count, features_range, absolute, normalize, clip,
    see_behind; order "sorted" only)."""

    def __init__(self, obs_config: Mapping[str, Any], lanes_count: int) -> None:
        self.features = list(obs_config.get("features") or ["presence", "x", "y", "vx", "vy"])
        self.count = int(obs_config.get("vehicles_count", 5))
        self.see_behind = bool(obs_config.get("see_behind", False))
        self.absolute = bool(obs_config.get("absolute", False))
        self.normalize = bool(obs_config.get("normalize", True))
        self.clip = bool(obs_config.get("clip", True))
        width = LANE_WIDTH * lanes_count
        self.ranges = dict(obs_config.get("features_range") or {
            "x": [-5.0 * MAX_SPEED, 5.0 * MAX_SPEED], "y": [-width, width],
            "vx": [-2 * MAX_SPEED, 2 * MAX_SPEED], "vy": [-2 * MAX_SPEED, 2 * MAX_SPEED]})
        self.index = [_COLUMNS[f] for f in self.features]

    @property
    def shape(self) -> tuple[int, int]:
        return (self.count, len(self.features))

    def observe(self, x, y, cos_h, sin_h, v) -> np.ndarray:
        """(N, vehicles_count, features) float32 from (N, V) arrays over the AV (column 0) and
        the other vehicles in road order (the FV, then the TVs)."""
        return self.observe_rows(x, y, cos_h, sin_h, v)[0]

    def observe_rows(self, x, y, cos_h, sin_h, v) -> tuple[np.ndarray, np.ndarray]:
        """`observe`, and which vehicle each row shows: (N, vehicles_count) int64, the column of
        the (N, V) arrays (0 the AV, 1 the FV, 2 + j TV j), -1 for an empty row. Both come from
        the same arrays, so with observation noise the rows are the noisy observation's."""
        n, size = x.shape
        dist = x - x[:, [AV]]
        dy = y - y[:, [AV]]
        close = np.sqrt(dist * dist + dy * dy) < PERCEPTION_DISTANCE
        if not self.see_behind:
            close &= dist > -2 * VEHICLE_LENGTH
        close = close[:, 1:]  # the others (the AV itself is row 0)
        # highway-env's close_vehicles_to: sorted by |distance along the lane|, stable in road
        # order on ties; the vehicles out of range last
        key = np.where(close, np.abs(dist[:, 1:]), np.inf)
        order = np.empty((n, size), dtype=np.int64)
        order[:, 0] = AV
        order[:, 1:] = 1 + np.argsort(key, axis=1, kind="stable")
        present = np.arange(size)[None, :] <= np.minimum(close.sum(axis=1), self.count - 1)[:, None]
        columns = {"x": x, "y": y, "vx": v * cos_h, "vy": v * sin_h}
        out = np.zeros((n, self.count, len(self.features)))
        k = min(size, self.count)
        for j, feature in enumerate(self.features):
            if feature == "presence":
                col = np.ones((n, size))
            else:
                col = np.take_along_axis(columns[feature], order, axis=1)
                if not self.absolute:
                    col[:, 1:] -= col[:, :1]
                if self.normalize and feature in self.ranges:
                    low, high = self.ranges[feature]
                    col = -1.0 + 2.0 * (col - low) / (high - low)
                    if self.clip:
                        col = np.minimum(np.maximum(col, -1), 1)  # np.clip, faster
            out[:, :k, j] = np.where(present, col, 0.0)[:, :k]
        rows = np.full((n, self.count), -1, dtype=np.int64)
        rows[:, :k] = np.where(present, order, -1)[:, :k]
        return out.astype(np.float32), rows
