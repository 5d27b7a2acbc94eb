"""The lane end (`av_lane_end`): a highway-env Obstacle where the AV's start lane ends, on both
backends.  The step-by-step parity of whole episodes is in tests/sim/batch/test_parity.py."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle

from socialdrive.sim.batch.collisions import handle_obstacle_collisions
from socialdrive.sim.batch.from_highway import scenarios_of
from socialdrive.sim.batch.simulator import BatchSimulator
from socialdrive.sim.config import make_config
from socialdrive.sim.constants import FV
from tests.sim.helpers import make_env


@pytest.mark.parametrize(("config", "words"), [
    ({"av_lane_end": -1.0}, ["av_lane_end", "(0, 9000]"]),
    ({"av_lane_end": "far"}, ["av_lane_end", "number"]),
    # the FV at its largest gap (80 + 60 m) must be behind the obstacle: 142.5 + 1 > 140
    ({"av_lane_end": 140.0}, ["av_lane_end", "fv_gap", "142.5"]),
])
def test_bad_lane_end_names_key(config, words):
    with pytest.raises(ValueError) as err:
        make_config(config)
    for w in words:
        assert w in str(err.value)


def test_no_lane_end_no_obstacle():
    env = make_env().unwrapped
    env.reset(seed=0)
    assert env.road.objects == [] and make_config()["av_lane_end"] is None
    assert BatchSimulator(1).lane_end is None


#: the FV 30 m (centres) behind the obstacle at 8 m/s, its IDM target speed its own speed
FV_BEHIND_END = {"av_x": 100.0, "av_speed": 8.0, "fv_gap": 40.0, "fv_speed": 8.0,
                 "av_lane_end": 170.0, "tv_gap": 60.0}


def test_fv_brakes_for_the_obstacle_as_for_a_stopped_leader():
    """The FV's first acceleration, worked by hand: IDM's free term is 0 (it drives at its
    target speed), the interaction term -3 (d*/30)^2 with d* = 10 + 8 * 1.5 + 8 * 8 / (2
    sqrt(3 * 5)) toward a leader of speed 0 (highway-env's Obstacle); without a lane end, 0.
    The batch backend gives the same."""
    d_star = 10 + 8 * 1.5 + 8 * 8 / (2 * np.sqrt(15))
    want = -3 * (d_star / 30) ** 2
    for config, expected in ((FV_BEHIND_END, want), ({**FV_BEHIND_END, "av_lane_end": None}, 0.0)):
        env = make_env(**config).unwrapped
        env.reset(seed=0)
        env.step(1)
        assert env.frame_log()[1]["fv_acc"] == pytest.approx(expected, abs=1e-12)
        sim = BatchSimulator(1, config)
        sim.reset(np.arange(1), scenarios_of([env]))
        sim.step(np.array([1]))  # the FV's acceleration of the last frame, compared with the log's
        assert sim.state.acc[0, FV] == pytest.approx(env.frame_log()[-1]["fv_acc"], abs=1e-12)


def test_obstacle_collisions_are_highway_envs():
    """Random vehicles close to an Obstacle: crashed flags and impacts as stock highway-env's
    `Vehicle.handle_collisions(obstacle, dt)` (the whole translation to the vehicle)."""
    rng = np.random.default_rng(5)
    n, dt, ox, oy = 600, 0.1, 50.0, 8.0
    x = rng.uniform(ox - 6, ox + 6, n)
    y = rng.uniform(oy - 3, oy + 3, n)
    h = rng.normal(0, 0.5, n)
    v = rng.uniform(0, 30, n)
    crashed = np.zeros((n, 1), dtype=bool)
    impact = np.zeros((n, 1, 2))
    has_impact = np.zeros((n, 1), dtype=bool)
    handle_obstacle_collisions(x[:, None], y[:, None], np.cos(h)[:, None], np.sin(h)[:, None],
                               v[:, None], crashed, impact, has_impact, dt, ox, oy)
    road = Road(network=RoadNetwork.straight_road_network(3, speed_limit=None))
    kinds = set()
    for i in range(n):
        veh = Vehicle(road, [x[i], y[i]], h[i], v[i])
        obstacle = Obstacle(road, [ox, oy])
        veh.handle_collisions(obstacle, dt)
        assert crashed[i, 0] == veh.crashed, i
        assert has_impact[i, 0] == (veh.impact is not None), i
        if veh.impact is not None:
            np.testing.assert_allclose(impact[i, 0], veh.impact, rtol=0, atol=1e-12)
        kinds.add((veh.crashed, veh.impact is not None))
    assert kinds == {(False, False), (True, True), (False, True)}
