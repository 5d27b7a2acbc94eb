"""highway-env's Kinematics observation type for `LaneChangeEnv`, computed by the shared kernel.

`FastKinematicObservation` (observation type "FastKinematics") reads the observer and the
other vehicles of the road (in road order) into arrays of shape (1, V) and calls
`socialdrive.sim.observation.KinematicsObserver`, without highway-env's pandas path.  The
road's objects (the lane end's `Obstacle`, `av_lane_end`) are given to it as rows, as highway-env's
stock `KinematicObservation` shows them (include_obstacles=True, its default); a road without
objects (no lane end) is observed as before.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from highway_env.envs.common.observation import ObservationType

from socialdrive.sim.highway.arrays import kinematics
from socialdrive.sim.noise import ObservationNoise
from socialdrive.sim.observation import KinematicsObserver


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
        self.options = {"features": list(features or ["presence", "x", "y", "vx", "vy"]),
                        "vehicles_count": vehicles_count, "features_range": features_range,
                        "absolute": absolute, "normalize": normalize, "clip": clip,
                        "see_behind": see_behind}
        self._observer: KinematicsObserver | None = None  # made at the first observation
        #: the vehicle each row of the last observation shows (0 the AV, 1 the FV, 2 + j TV j;
        #: -2 the lane end's obstacle, -1 an empty row), in the env's info as `obs_rows`
        self.rows = np.full(vehicles_count, -1, dtype=np.int64)
        self._noise = ObservationNoise.from_config(env.config)  # seeded by each reset(seed=s)

    def space(self) -> spaces.Space:
        return spaces.Box(shape=(self.options["vehicles_count"], len(self.options["features"])),
                          low=-np.inf, high=np.inf, dtype=np.float32)

    def observe(self) -> np.ndarray:
        if not self.env.road:
            return np.zeros(self.space().shape, dtype=np.float32)
        ego = self.observer_vehicle
        others = [v for v in self.env.road.vehicles if v is not ego]  # any number, road order
        if self._observer is None:  # highway-env's default y range: the observer's side lanes
            lanes = len(self.env.road.network.all_side_lanes(ego.lane_index))
            self._observer = KinematicsObserver(self.options, lanes)
        arrays = self._noise.apply(*kinematics([ego, *others]), episode_of=self.env)
        objects = self.env.road.objects  # after the vehicles, as Road.close_objects_to
        where = (None if not objects else (np.array([[o.position[0] for o in objects]]),
                                           np.array([[o.position[1] for o in objects]])))
        obs, rows = self._observer.observe_rows(*arrays, objects=where)
        self.rows = rows[0]  # 0 the AV, 1 the FV, 2 + j TV j, -2 an obstacle, -1 none
        return obs[0]
