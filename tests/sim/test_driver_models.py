"""Our highway-env vehicles (pure IDM/MOBIL of `driver_models`) behave exactly as stock IDMVehicle."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import MDPVehicle

from socialdrive.sim import driver_models as dm
from socialdrive.sim.highway.vehicles import ForwardVehicle


def test_constants_are_highway_envs():
    for name in ("ACC_MAX", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN", "DISTANCE_WANTED", "TIME_WANTED",
                 "DELTA", "POLITENESS", "LANE_CHANGE_MIN_ACC_GAIN",
                 "LANE_CHANGE_MAX_BRAKING_IMPOSED", "LANE_CHANGE_DELAY"):
        assert getattr(dm, name) == getattr(IDMVehicle, name), name
    assert tuple(IDMVehicle.DELTA_RANGE) == dm.DELTA_RANGE


def _scene(cls, states, lanes=3):
    road = Road(network=RoadNetwork.straight_road_network(lanes, speed_limit=None),
                np_random=np.random.default_rng(0))
    vehicles = []
    for k, (x, y, h, v, tgt, delta, timer) in enumerate(states):
        if k == 0:  # an MDP vehicle among them, as the AV is
            veh = MDPVehicle(road, [x, y], h, v, target_speeds=[20.0, 25.0, 30.0])
        else:
            veh = cls(road, [x, y], h, v, target_speed=tgt, timer=timer)
            veh.DELTA = delta
        vehicles.append(veh)
    road.vehicles.extend(vehicles)
    return road, vehicles


def _random_states(rng, n):
    states = []
    for _ in range(n):
        lane = rng.integers(3)
        states.append((rng.uniform(0, 120), 4.0 * lane + rng.normal(0, 0.8), rng.normal(0, 0.05),
                       rng.uniform(0, 42), rng.uniform(15, 40), rng.uniform(3.5, 4.5),
                       rng.uniform(0.0, 1.5)))
    return states


@pytest.mark.parametrize("seed", range(40))
def test_acceleration_mobil_and_act_equal_stock_idm(seed):
    rng = np.random.default_rng(seed)
    states = _random_states(rng, int(rng.integers(3, 6)))
    road_s, stock = _scene(IDMVehicle, states)
    road_o, ours = _scene(ForwardVehicle, states)
    n = len(states)
    for i in range(1, n):
        for j in [None, *range(n)]:
            for e in range(n):
                a_s = stock[i].acceleration(stock[e], None if j is None else stock[j])
                a_o = ours[i].acceleration(ours[e], None if j is None else ours[j])
                assert a_o == pytest.approx(a_s, rel=1e-12, abs=1e-12)
        assert ours[i].acceleration(None) == stock[i].acceleration(None) == 0
        for lane in road_s.network.side_lanes(stock[i].lane_index):
            assert ours[i].mobil(lane) == stock[i].mobil(lane)
    for s, o in zip(stock, ours, strict=True):
        s.act()
        o.act()
    for s, o in zip(stock, ours, strict=True):
        assert o.target_lane_index == s.target_lane_index
        assert o.action["acceleration"] == pytest.approx(s.action["acceleration"], rel=1e-12, abs=1e-12)
        assert o.action["steering"] == pytest.approx(s.action["steering"], rel=1e-12, abs=1e-12)
        assert getattr(o, "timer", 0) == getattr(s, "timer", 0)


def test_mobil_changes_lane_somewhere():
    """The random scenes above include lane changes (so the MOBIL comparison is not vacuous)."""
    changes = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        states = _random_states(rng, int(rng.integers(3, 6)))
        _, ours = _scene(ForwardVehicle, states)
        for o in ours[1:]:
            lane = o.lane_index
            o.act()
            changes += o.target_lane_index != lane
    assert changes > 0


def test_pure_functions_take_arrays():
    v = np.array([10.0, 20.0, 30.0])
    a = dm.idm_acceleration(v, 25.0, np.array([3.5, 4.0, 4.5]), has_front=np.array([True, False, True]),
                            gap=np.array([20.0, np.inf, 8.0]), front_speed=np.array([10.0, 0.0, 35.0]))
    scalar = [float(dm.idm_acceleration(v[0], 25.0, 3.5, has_front=True, gap=20.0, front_speed=10.0)),
              float(dm.idm_acceleration(v[1], 25.0, 4.0)),
              float(dm.idm_acceleration(v[2], 25.0, 4.5, has_front=True, gap=8.0, front_speed=35.0))]
    np.testing.assert_allclose(a, scalar, rtol=0, atol=0)


def test_initial_timer_is_highway_envs():
    road = Road(network=RoadNetwork.straight_road_network(3, speed_limit=None))
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, y = rng.uniform(-50, 500), 4.0 * rng.integers(3)
        assert IDMVehicle(road, [x, y], 0.0, 20.0).timer == dm.initial_timer(x, y)


@pytest.mark.parametrize("seed", range(20))
def test_slow_and_reversing_vehicles_equal_stock_idm(seed):
    """Speeds around 0 (a stopped or reversing vehicle: IDM's free term takes max(v, 0))."""
    rng = np.random.default_rng(1000 + seed)
    states = [(x, y, h, rng.uniform(-5, 5), tgt, d, t)
              for x, y, h, _, tgt, d, t in _random_states(rng, 4)]
    _, stock = _scene(IDMVehicle, states)
    _, ours = _scene(ForwardVehicle, states)
    for i in range(1, 4):
        for j in [None, *range(4)]:
            for e in range(4):
                a_s = stock[i].acceleration(stock[e], None if j is None else stock[j])
                a_o = ours[i].acceleration(ours[e], None if j is None else ours[j])
                assert a_o == pytest.approx(a_s, rel=1e-12, abs=1e-12)


def test_mobil_with_politeness_equals_stock():
    """POLITENESS is 0 in highway-env (and here), which hides the followers' terms of MOBIL:
    with 0.5 on both the decisions still agree, and some differ from the selfish ones."""
    agree = differ = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        states = _random_states(rng, int(rng.integers(3, 6)))
        road_s, stock = _scene(IDMVehicle, states)
        _, ours = _scene(ForwardVehicle, states)
        for s, o in zip(stock[1:], ours[1:], strict=True):
            for lane in road_s.network.side_lanes(s.lane_index):
                selfish = s.mobil(lane)
                s.POLITENESS = o.POLITENESS = 0.5
                assert o.mobil(lane) == s.mobil(lane)
                agree += 1
                differ += s.mobil(lane) != selfish
                s.POLITENESS = o.POLITENESS = dm.POLITENESS
    assert agree > 50 and differ > 0, (agree, differ)


def test_mobil_thresholds_as_highway_env():
    """At the thresholds: a new follower braking at exactly max_braking is still safe, a gain of
    exactly min_gain is enough (highway-env rejects only `< -max_braking` and `< min_gain`)."""
    base = dict(new_following_a=0.0, self_a=0.0, old_following_a=0.0, old_following_pred_a=0.0)
    assert dm.mobil_decision(new_following_pred_a=-2.0, self_pred_a=1.0, **base)
    assert not dm.mobil_decision(new_following_pred_a=-2.01, self_pred_a=1.0, **base)
    assert dm.mobil_decision(new_following_pred_a=0.0, self_pred_a=0.2, **base)
    assert not dm.mobil_decision(new_following_pred_a=0.0, self_pred_a=0.19, **base)


def test_not_zero_and_the_lane_change_clock_are_highway_envs():
    from highway_env import utils

    for x in (-0.02, -0.01, -0.005, -0.0, 0.0, 0.005, 0.01, 0.02, 3.0):
        assert float(dm.not_zero(x)) == utils.not_zero(x), x
    for timer in (0.0, 0.5, 1.0, 1.0 + 1e-12, 1.5):
        assert bool(dm.lane_change_due(timer)) == utils.do_every(dm.LANE_CHANGE_DELAY, timer)
