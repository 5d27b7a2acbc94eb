"""The numpy Kinematics observation equals highway-env's pandas one for the same state."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.envs.common.observation import KinematicObservation

from socialdrive.sim.highway.observation import FastKinematicObservation
from socialdrive.sim.observation import OBSTACLE_ROW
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


#: a lane end 160 m ahead of the AV, congested speeds, a stream of three TVs
LANE_END = 260.0
LANE_END_CONFIG = dict(av_x=100.0, av_lane_end=LANE_END, av_speed=[10.0, 14.0],
                       av_target_speeds=[0.0, 5.0, 10.0, 15.0], fv_gap=[20.0, 40.0],
                       fv_speed=[8.0, 12.0], tv_gap=[0.0, 30.0], tv_speed=[10.0, 14.0],
                       tv_count=3, tv_headway_median=0.8, duration=25.0)
LANE_END_OPTIONS = [*OPTIONS, *STREAM_OPTIONS,
                    dict(features=["presence", "x", "y", "vx", "vy"], vehicles_count=6,
                         see_behind=False)]


def stock_rows(base, options) -> list[int]:
    """The code of each row of stock highway-env's observation, from highway-env's own list
    (`Road.close_objects_to`, obstacles included): 0 the AV, 1 the FV, 2 + j TV j, -2 an
    obstacle, -1 an empty row."""
    vehicles = [base.vehicle, base.fv, *base.tvs]
    count = options["vehicles_count"]
    close = base.road.close_objects_to(base.vehicle, base.PERCEPTION_DISTANCE, count=count - 1,
                                       see_behind=options["see_behind"], sort=True)
    codes = [0] + [next((i for i, v in enumerate(vehicles) if v is o), -2) for o in close]
    return codes + [-1] * (count - len(codes))


@pytest.mark.parametrize("options", LANE_END_OPTIONS)
def test_lane_end_equals_stock_kinematics(options):
    """With a lane end the obstacle is a row, as in stock highway-env's observation (its
    default include_obstacles=True): the same matrix, and the rows' codes are highway-env's
    own list of the objects close to the AV. Seeded episodes of random actions, the AV driving
    up to the obstacle, into it or past it in the TVs' lane."""
    env = make_env(**LANE_END_CONFIG)
    base = env.unwrapped
    rng = np.random.default_rng(7)
    shown = 0
    for seed in range(3):
        env.reset(seed=seed)
        fast = FastKinematicObservation(base, **options)
        stock = KinematicObservation(base, **options)
        for _ in range(60):
            a, b = fast.observe(), stock.observe()
            assert a.dtype == b.dtype and a.shape == b.shape
            np.testing.assert_array_equal(a, b)
            assert fast.rows.tolist() == stock_rows(base, options)
            shown += int((fast.rows == OBSTACLE_ROW).any())
            _, _, term, trunc, _ = env.step(int(rng.choice([0, 1, 1, 3])))
            if term or trunc:
                break
    assert shown > 0


@pytest.mark.parametrize("see_behind", [True, False])
@pytest.mark.parametrize("count", [2, 3, 6])
@pytest.mark.parametrize("dx", [-12.0, -10.0, -9.5, 0.0, 10.0, 150.0, 199.5, 200.5])
def test_lane_end_row_placed(dx, count, see_behind):
    """The obstacle `dx` m ahead of the AV (negative: behind it), the FV 10 m ahead and TV 0
    10 m behind (a tie with the obstacle at |dx| = 10 m), the other TVs far behind: stock
    highway-env's matrix and rows. Worked by hand: the obstacle is seen within the perception
    distance (200 m, centres; the AV 4 m to its side here) and not more than two vehicle lengths
    (10 m) behind the AV, whatever see_behind; on a tie it comes after the vehicles."""
    env = make_env(**LANE_END_CONFIG)
    base = env.unwrapped
    env.reset(seed=0)
    av = base.vehicle
    av.position[:] = [LANE_END - dx, 4.0]  # in the TVs' lane, beside the lane end's lane
    base.fv.position[0] = av.position[0] + 10.0
    for j, tv in enumerate(base.tvs):
        tv.position[0] = av.position[0] - 10.0 - 300.0 * j
    options = dict(features=["presence", "x", "y", "vx", "vy"], vehicles_count=count,
                   see_behind=see_behind)
    fast = FastKinematicObservation(base, **options)
    np.testing.assert_array_equal(fast.observe(), KinematicObservation(base, **options).observe())
    assert fast.rows.tolist() == stock_rows(base, options)
    seen = -10.0 < dx and np.hypot(dx, 4.0) < 200.0
    others = [1, 2] if see_behind else [1]  # the FV, and TV 0 when seen behind
    nearer = [c for c in others if 10.0 <= abs(dx)] if abs(dx) >= 10.0 else []
    # by hand: the obstacle's place among the others, sorted by |dx| (after them on the tie)
    place = len(nearer) + 1 if seen else None
    want_obstacle = seen and place <= count - 1
    assert (OBSTACLE_ROW in fast.rows) == want_obstacle
    if want_obstacle:
        assert fast.rows[place] == OBSTACLE_ROW
