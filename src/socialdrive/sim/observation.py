"""highway-env's Kinematics observation of the AV, written once over the arrays of N envs.

Both backends call `KinematicsObserver.observe`: the batch simulator with its state arrays, the
highway-env env through `socialdrive.sim.highway.observation.FastKinematicObservation` (its
vehicles as arrays of shape (1, V), V = 2 + tv_count).  It returns exactly what highway-env's pandas
`KinematicObservation` returns for the same state and options (tests/sim/test_observation.py):
row 0 the AV (absolute); then the other vehicles within PERCEPTION_DISTANCE, nearest first along
the AV's lane (stable in road order on ties: the FV, then the TVs), relative to the AV; normalised by lmap to
[-1, 1] with highway-env's ranges, clipped, zero rows for missing vehicles; float32.

A road's obstacles (the lane end's, `av_lane_end`) are rows too when given (`objects`), as in
highway-env's `KinematicObservation` (include_obstacles=True, its default): `Road.close_objects_to`
lists the vehicles, then the objects, and sorts the whole list by |distance along the lane|
(stable: an obstacle after the vehicles on a tie); an object is seen within PERCEPTION_DISTANCE
and not more than two vehicle lengths behind the AV, whatever `see_behind`; its features are
those of an `Obstacle` (speed 0, heading 0: vx = vy = 0). Its row's code is `OBSTACLE_ROW`.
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
#: `observe_rows`' code of a row that shows an obstacle (the lane end); -1 is an empty row
OBSTACLE_ROW = -2
EMPTY_ROW = -1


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

    def observe(self, x, y, cos_h, sin_h, v, objects=None) -> np.ndarray:
        """(N, vehicles_count, features) float32 from (N, V) arrays over the AV (column 0) and
        the other vehicles in road order (the FV, then the TVs); `objects`: None (no obstacle)
        or the obstacles' (x, y), arrays (N, M) (or broadcastable to them)."""
        return self.observe_rows(x, y, cos_h, sin_h, v, objects)[0]

    def observe_rows(self, x, y, cos_h, sin_h, v, objects=None) -> tuple[np.ndarray, np.ndarray]:
        """`observe`, and which vehicle each row shows: (N, vehicles_count) int64, the column of
        the (N, V) arrays (0 the AV, 1 the FV, 2 + j TV j), `OBSTACLE_ROW` (-2) for an obstacle,
        `EMPTY_ROW` (-1) for an empty row. Both come from the same arrays, so with observation
        noise the rows are the noisy observation's (the obstacles are never noised: `objects`
        come as given)."""
        n, vehicles = x.shape
        if objects is not None:  # the objects after the vehicles, as Road.close_objects_to
            ox, oy = (np.broadcast_to(np.asarray(a, dtype=float), (n, np.shape(a)[-1]))
                      for a in objects)
            still = np.zeros_like(ox)
            x, y = np.concatenate([x, ox], axis=1), np.concatenate([y, oy], axis=1)
            v = np.concatenate([v, still], axis=1)  # an Obstacle: speed 0, heading 0
            cos_h = np.concatenate([cos_h, still + 1.0], axis=1)
            sin_h = np.concatenate([sin_h, still], axis=1)
        size = x.shape[1]
        dist = x - x[:, [AV]]
        dy = y - y[:, [AV]]
        close = np.sqrt(dist * dist + dy * dy) < PERCEPTION_DISTANCE
        if not self.see_behind:
            close &= dist > -2 * VEHICLE_LENGTH
        elif size > vehicles:  # objects behind are never seen, whatever see_behind
            close[:, vehicles:] &= dist[:, vehicles:] > -2 * VEHICLE_LENGTH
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
        shown = np.where(order < vehicles, order, OBSTACLE_ROW)
        rows = np.full((n, self.count), EMPTY_ROW, dtype=np.int64)
        rows[:, :k] = np.where(present, shown, EMPTY_ROW)[:, :k]
        return out.astype(np.float32), rows
