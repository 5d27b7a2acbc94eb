"""The recorded view of a stream of TVs (`recording.fit_view`): on `dense` every vehicle of the
starting scene is drawn in the first frame, however far back the stream starts.

The reference is highway-env's own screen geometry (`WorldSurface.pos2pix` of the viewer it
built from the config) and the drawn pixels, not the arithmetic of `fit_view`.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from highway_env.road.graphics import WorldSurface

import socialdrive  # noqa: F401  (registers the environment)
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.recording import capture_frame, prepare_rendering

#: held-out seeds of `dense`: 2000000002 starts the stream about 275 m behind the AV (past the
#: default view's 64 m), 2000000238 about 550 m (the furthest of the first 400 held-out seeds)
DENSE_SEEDS = (2000000002, 2000000238)


def _first_frame(config: dict, seed: int):
    prepare_rendering("rgb_array")
    env = gym.make(ENV_ID, config=config, render_mode="rgb_array")
    base = env.unwrapped
    base.reset(seed=seed)
    frames: list[np.ndarray] = []
    capture_frame(base, frames)
    return env, base, frames[0]


@pytest.mark.parametrize("seed", DENSE_SEEDS)
def test_dense_first_frame_shows_every_vehicle(seed):
    env, base, frame = _first_frame({"preset": "dense"}, seed)
    try:
        surface = base.viewer.sim_surface
        h, w = frame.shape[:2]
        av_x = base.vehicle.position[0]
        behind = min(v.position[0] for v in base.road.vehicles) - av_x
        assert behind < -64.0, "the seed no longer starts the stream out of the default view"
        assert len(base.road.vehicles) == 6  # AV, FV and the four TVs
        for v in base.road.vehicles:
            px, py = surface.pos2pix(float(v.position[0]), float(v.position[1]))
            assert 0 <= px < w and 0 <= py < h, (v.position, (px, py), (w, h))
            # a vehicle is drawn at its centre: neither road grey nor a lane marking
            pixel = tuple(int(c) for c in frame[py, px])
            assert pixel not in (WorldSurface.GREY, WorldSurface.WHITE), (v.position, pixel)
    finally:
        env.close()


def test_one_tv_keeps_the_default_view():
    """`interactive` (one TV) is drawn at 800 x 200 at 5 px/m, the AV at 40 %."""
    env, base, frame = _first_frame({"preset": "interactive"}, DENSE_SEEDS[0])
    try:
        assert frame.shape == (200, 800, 3)
        px, _ = base.viewer.sim_surface.pos2pix(float(base.vehicle.position[0]), 0.0)
        assert px == 320
        assert base.viewer.sim_surface.scaling == 5.0
    finally:
        env.close()


def test_a_users_view_is_kept():
    """A scale the user set stays, and so does the default width: nothing is fitted."""
    env, base, frame = _first_frame({"preset": "dense", "scaling": 3.0}, DENSE_SEEDS[0])
    try:
        assert frame.shape == (200, 800, 3)
        assert base.viewer.sim_surface.scaling == 3.0
    finally:
        env.close()
