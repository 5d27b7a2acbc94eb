"""The numpy Kinematics observation equals highway-env's pandas one for the same state."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.envs.common.observation import KinematicObservation

from socialdrive.sim.highway.observation import FastKinematicObservation
from tests.sim.helpers import make_env

OPTIONS = [
    dict(features=["x", "y", "vx", "vy"], vehicles_count=3, see_behind=True),
    dict(features=["presence", "x", "y", "vx", "vy"], vehicles_count=5, see_behind=True),
    dict(features=["x", "y", "vx", "vy"], vehicles_count=2, see_behind=False),
    dict(features=["x", "vx"], vehicles_count=3, see_behind=True, normalize=False),
    dict(features=["x", "y", "vx", "vy"], vehicles_count=3, see_behind=True, absolute=True),
    dict(features=["x", "y"], vehicles_count=3, see_behind=True, clip=False),
]


@pytest.mark.parametrize("options", OPTIONS)
def test_equals_stock_kinematics(options):
    env = make_env()
    base = env.unwrapped
    rng = np.random.default_rng(0)
    for seed in range(3):
        env.reset(seed=seed)
        fast = FastKinematicObservation(base, **options)
        stock = KinematicObservation(base, **options)
        done = False
        while not done:
            a, b = fast.observe(), stock.observe()
            assert a.dtype == b.dtype and a.shape == b.shape
            np.testing.assert_array_equal(a, b)
            _, _, term, trunc, _ = env.step(int(rng.integers(5)))
            done = term or trunc


def test_tv_behind_is_visible():
    env = make_env(preset="paper-case-1")
    obs, _ = env.reset(seed=0)
    # rows: AV, then the TV 10 m behind (nearer than the FV 50 m ahead)
    assert obs[1][0] < 0  # relative x of the nearest other vehicle: behind
    assert obs[2][0] > 0


STREAM_OPTIONS = [
    dict(features=["presence", "x", "y", "vx", "vy"], vehicles_count=7, see_behind=True),
    dict(features=["x", "y", "vx", "vy"], vehicles_count=3, see_behind=True),  # capped
    dict(features=["x", "vx"], vehicles_count=4, see_behind=False, normalize=False),
]


@pytest.mark.parametrize("tv_count", [2, 3, 4])  # V = 4, 5, 6 (V = 3 above)
@pytest.mark.parametrize("options", STREAM_OPTIONS)
def test_equals_stock_kinematics_in_a_stream(tv_count, options):
    env = make_env(tv_count=tv_count, tv_gap=[0.0, 20.0], tv_headway_median=0.8)
    base = env.unwrapped
    rng = np.random.default_rng(tv_count)
    env.reset(seed=tv_count)
    fast = FastKinematicObservation(base, **options)
    stock = KinematicObservation(base, **options)
    for _ in range(12):
        np.testing.assert_array_equal(fast.observe(), stock.observe())
        _, _, term, trunc, _ = env.step(int(rng.integers(5)))
        if term or trunc:
            break


def test_stream_ties_keep_road_order():
    """Vehicles at equal distances from the AV: highway-env's stable sort keeps road order."""
    env = make_env(tv_count=3)
    base = env.unwrapped
    env.reset(seed=0)
    av = base.vehicle
    x0 = av.position[0]
    for v, dx in zip([base.fv, *base.tvs], [10.0, -10.0, 10.0, -10.0], strict=True):
        v.position[0] = x0 + dx
    options = dict(features=["x", "y"], vehicles_count=5, see_behind=True, normalize=False)
    fast = FastKinematicObservation(base, **options).observe()
    np.testing.assert_array_equal(fast, KinematicObservation(base, **options).observe())
    np.testing.assert_array_equal(fast[1:, 0], [10.0, -10.0, 10.0, -10.0])  # FV, TV 0, TV 1, TV 2
