"""highway-env's Kinematics observation, written in numpy without its pandas path.

`FastKinematicObservation` returns exactly what `highway_env`'s `KinematicObservation` returns
for the same state and the same options (tested in tests/sim/test_observation.py): the observer
in the first row with absolute coordinates, then the nearest vehicles sorted by their distance
along the observer's lane, relative to the observer, then normalised by `lmap` to [-1, 1] and
clipped, and zero rows for missing vehicles.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from highway_env.envs.common.observation import ObservationType
from highway_env.road.lane import AbstractLane
from highway_env.vehicle.kinematics import Vehicle


class FastKinematicObservation(ObservationType):
    """Kinematics features (subset of presence, x, y, vx, vy) of the observer and its neighbours."""

    def __init__(
        self,
        env,
        features: list[str] | None = None,
        vehicles_count: int = 5,
        features_range: dict[str, list[float]] | None = None,
        absolute: bool = False,
        order: str = "sorted",
        normalize: bool = True,
        clip: bool = True,
        see_behind: bool = False,
        **kwargs,
    ) -> None:
        super().__init__(env)
        if order != "sorted":
            raise ValueError("FastKinematicObservation supports order='sorted' only")
        self.features = list(features or ["presence", "x", "y", "vx", "vy"])
        self.vehicles_count = vehicles_count
        self.features_range = features_range
        self.absolute = absolute
        self.normalize = normalize
        self.clip = clip
        self.see_behind = see_behind
        self._columns = {"presence": 0, "x": 1, "y": 2, "vx": 3, "vy": 4}
        self._feature_index = [self._columns[f] for f in self.features]

    def space(self) -> spaces.Space:
        return spaces.Box(
            shape=(self.vehicles_count, len(self.features)),
            low=-np.inf, high=np.inf, dtype=np.float32,
        )

    def _default_ranges(self) -> dict[str, list[float]]:
        side_lanes = self.env.road.network.all_side_lanes(self.observer_vehicle.lane_index)
        width = AbstractLane.DEFAULT_WIDTH * len(side_lanes)
        return {
            "x": [-5.0 * Vehicle.MAX_SPEED, 5.0 * Vehicle.MAX_SPEED],
            "y": [-width, width],
            "vx": [-2 * Vehicle.MAX_SPEED, 2 * Vehicle.MAX_SPEED],
            "vy": [-2 * Vehicle.MAX_SPEED, 2 * Vehicle.MAX_SPEED],
        }

    def observe(self) -> np.ndarray:
        if not self.env.road:
            return np.zeros(self.space().shape, dtype=np.float32)
        ego = self.observer_vehicle
        others = [v for v in self.env.road.vehicles if v is not ego]
        rows = np.zeros((1 + len(others), 5))
        rows[0] = (1.0, ego.position[0], ego.position[1], *ego.velocity)
        n = 1
        if others:
            pos = np.array([v.position for v in others])
            close = np.linalg.norm(pos - ego.position, axis=1) < self.env.PERCEPTION_DISTANCE
            lane = ego.lane
            s_ego = lane.local_coordinates(ego.position)[0]
            dist = np.array([lane.local_coordinates(p)[0] for p in pos]) - s_ego
            if not self.see_behind:
                close &= dist > -2 * ego.LENGTH
            idx = np.flatnonzero(close)
            idx = idx[np.argsort(np.abs(dist[idx]), kind="stable")][: self.vehicles_count - 1]
            for i in idx:
                v = others[i]
                rows[n] = (1.0, v.position[0], v.position[1], *v.velocity)
                n += 1
            if not self.absolute and n > 1:
                rows[1:n, 1:] -= rows[0, 1:]
        obs = rows[:n, self._feature_index]
        if self.normalize:
            if not self.features_range:
                self.features_range = self._default_ranges()
            for feature, (low, high) in self.features_range.items():
                if feature in self.features:
                    j = self.features.index(feature)
                    obs[:, j] = -1.0 + 2.0 * (obs[:, j] - low) / (high - low)
                    if self.clip:
                        obs[:, j] = np.clip(obs[:, j], -1, 1)
        out = np.zeros((self.vehicles_count, len(self.features)))
        out[: min(n, self.vehicles_count)] = obs[: self.vehicles_count]
        return out.astype(np.float32)
