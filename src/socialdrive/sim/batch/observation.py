"""highway-env's Kinematics observation of the AV on arrays (as `FastKinematicObservation`).

Row 0: the AV (absolute); then the other vehicles within PERCEPTION_DISTANCE, nearest first along
the AV's lane (stable: the FV before the TV on ties), relative to the AV; normalised by lmap to
[-1, 1] with the same ranges, clipped, zero rows for missing vehicles; float32.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim.batch import AV, FV, TV
from socialdrive.sim.batch.road import LANE_WIDTH

MAX_SPEED = 40.0  # highway_env Vehicle.MAX_SPEED: the default feature ranges
PERCEPTION_DISTANCE = 5.0 * MAX_SPEED  # AbstractEnv.PERCEPTION_DISTANCE
_COLUMNS = {"presence": 0, "x": 1, "y": 2, "vx": 3, "vy": 4}


class KinematicsObserver:
    """Observations of N AVs from the config's `observation` dict."""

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
        n = x.shape[0]
        vx, vy = v * cos_h, v * sin_h
        table = np.stack([np.ones_like(x), x, y, vx, vy], axis=-1)  # (N, 3, 5)
        dist = x - x[:, [AV]]
        dx, dy = x - x[:, [AV]], y - y[:, [AV]]
        close = np.sqrt(dx * dx + dy * dy) < PERCEPTION_DISTANCE
        if not self.see_behind:
            close &= dist > -2 * 5.0
        key = np.abs(dist)
        cf, ct = close[:, FV], close[:, TV]
        fv_first = cf & (~ct | (key[:, FV] <= key[:, TV]))
        first = np.where(fv_first, FV, TV)
        second = np.where(fv_first, TV, FV)
        n_others = np.minimum(cf.astype(int) + ct, self.count - 1)
        rows = np.zeros((n, 3, 5))
        rows[:, 0] = table[:, AV]
        r = np.arange(n)
        rows[:, 1] = table[r, first]
        rows[:, 2] = table[r, second]
        if not self.absolute:
            rows[:, 1:, 1:] -= rows[:, :1, 1:]
        obs = rows[:, :, self.index]
        if self.normalize:
            for feature, (low, high) in self.ranges.items():
                if feature in self.features:
                    j = self.features.index(feature)
                    obs[:, :, j] = -1.0 + 2.0 * (obs[:, :, j] - low) / (high - low)
                    if self.clip:
                        obs[:, :, j] = np.clip(obs[:, :, j], -1, 1)
        present = np.arange(3)[None, :] <= n_others[:, None]
        obs = np.where(present[:, :, None], obs, 0.0)
        out = np.zeros((n, self.count, len(self.features)))
        k = min(3, self.count)
        out[:, :k] = obs[:, :k]
        return out.astype(np.float32)
