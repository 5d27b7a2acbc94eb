"""A stream of target-lane vehicles (`tv_count` > 1): the draws, the spawn, the scenario format,
the neighbour search over V vehicles and the infos, on both backends (the step parity is in
tests/sim/batch/test_parity.py, the sampler's distributions in tests/sim/test_scenario_draws.py)."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle

from socialdrive.sim import config as cfg
from socialdrive.sim.batch.road import neighbours, own_lane_fronts
from socialdrive.sim.batch.scenario import (
    check_scenarios,
    sample_scenarios,
    scenarios_from_uniforms,
    uniform_columns,
)
from socialdrive.sim.batch.simulator import BatchSimulator
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.constants import VEHICLE_LENGTH
from socialdrive.sim.highway.env import STREAM_KEYS, LaneChangeEnv


def test_neighbours_of_five_vehicles_are_highway_envs():
    """Road.neighbour_vehicles over random states of five vehicles, x on a 2.5 m grid (many
    ties: the front is the later one in road order, the rear the earlier one)."""
    rng = np.random.default_rng(0)
    n, size = 300, 5
    x = rng.integers(0, 8, size=(n, size)) * 2.5 + 10.0
    y = rng.choice([0.0, 4.0, 8.0], size=(n, size)) + rng.choice([0.0, 1.2, -2.7], size=(n, size))
    road = Road(network=RoadNetwork.straight_road_network(3, speed_limit=None))
    lane = np.zeros((n, size), dtype=np.int64)
    fronts = np.zeros((n, size, 3), dtype=np.int64)
    rears = np.zeros((n, size, 3), dtype=np.int64)
    for r in range(n):
        road.vehicles = [Vehicle(road, [x[r, j], y[r, j]], 0.0, 20.0) for j in range(size)]
        for j, v in enumerate(road.vehicles):
            lane[r, j] = v.lane_index[2]
            for li in range(3):
                f, b = road.neighbour_vehicles(v, ("0", "1", li))
                fronts[r, j, li] = -1 if f is None else road.vehicles.index(f)
                rears[r, j, li] = -1 if b is None else road.vehicles.index(b)
    for ego in range(size):
        for li in range(3):
            f, b = neighbours(x, y, ego, np.full(n, li))
            np.testing.assert_array_equal(f, fronts[:, ego, li])
            np.testing.assert_array_equal(b, rears[:, ego, li])
    own = np.take_along_axis(fronts, lane[:, :, None], axis=2)[:, :, 0]
    np.testing.assert_array_equal(own_lane_fronts(x, y, lane), own)
    assert (own >= 0).mean() > 0.3


def test_stream_draws_by_hand():
    """The inverse transforms of a stream of two TVs, hand-worked (default config)."""
    c = cfg.make_config({"tv_count": 2})
    columns = uniform_columns(2)
    assert columns[:10] == uniform_columns(1) and columns[10:] == (
        "intention1", "svo1", "headway1", "speed1", "reaction1", "delta1")
    u = np.full((2, len(columns)), 0.5)
    u[:, columns.index("tv_speed")] = 0.25  # TV 0: 36 + 8 / 4 = 38 m/s
    u[:, columns.index("speed1")] = 0.75  # TV 1: 42 m/s
    u[:, columns.index("intention1")] = [0.1, 0.9]  # < p_yield = 0.444: yielding, passing
    u[1, columns.index("headway1")] = 1e-9  # z = -6: h = max(0.5, 1.5 exp(-3)) = 0.5 s
    sc = scenarios_from_uniforms(c, u)
    assert sc["tv_speed"].shape == (2, 2)
    np.testing.assert_allclose(sc["tv_speed"], [[38.0, 42.0], [38.0, 42.0]])
    # TV 0 15 m behind; TV 1 behind it at 1.5 s (z = 0) over its 42 m/s: 15 + 5 + 63 = 83 m
    np.testing.assert_allclose(sc["tv_gap"][0], [15.0, 15.0 + VEHICLE_LENGTH + 1.5 * 42.0])
    np.testing.assert_allclose(sc["tv_gap"][1], [15.0, 15.0 + VEHICLE_LENGTH + 0.5 * 42.0])
    assert sc["tv_intention"][:, 1].tolist() == ["yielding", "passing"]
    assert sc["tv_intention"][:, 0].tolist() == ["passing", "passing"]  # 0.5 >= 0.444
    np.testing.assert_allclose(sc["tv_svo_deg"], [[5.0, 60.0], [5.0, 5.0]])  # class means (z = 0)
    np.testing.assert_allclose(sc["tv_reaction_time"], 0.55)
    np.testing.assert_allclose(sc["tv_delta"], 4.0)
    for key in ("av_speed", "fv_gap", "fv_speed", "fv_delta"):
        assert sc[key].shape == (2,)
    with pytest.raises(ValueError, match=r"\(n, 16\) for tv_count=2"):
        scenarios_from_uniforms(c, u[:, :10])


def _replayed_reset(seed: int, k: int, config: dict) -> dict:
    """LaneChangeEnv._reset's draws replayed from the same generator, in the documented order."""
    c = cfg.make_config({**config, "tv_count": k})
    rng = np.random.default_rng(seed)  # gymnasium's seeding: PCG64(SeedSequence(seed))

    def tv_draws():
        u = rng.uniform()
        intention = "yielding" if u < c["p_yield"] else "passing"
        return intention, float(np.clip(rng.normal(c[f"svo_{intention}_mean"],
                                                   c[f"svo_{intention}_std"]), 0, 90))

    intention, svo = tv_draws()
    av_speed, fv_gap, fv_speed = rng.uniform(28, 32), rng.uniform(40, 60), rng.uniform(22, 27)
    gaps, speeds = [rng.uniform(5, 25)], [rng.uniform(36, 44)]
    reactions, intentions, svos = [rng.uniform(0.3, 0.8)], [intention], [svo]
    for _ in range(1, k):
        i, s = tv_draws()
        z = rng.normal()
        speeds.append(rng.uniform(36, 44))
        reactions.append(rng.uniform(0.3, 0.8))
        h = max(c["tv_headway_min"], c["tv_headway_median"] * np.exp(c["tv_headway_sigma"] * z))
        gaps.append(gaps[-1] + VEHICLE_LENGTH + h * speeds[-1])
        intentions.append(i)
        svos.append(s)
    deltas = [rng.uniform(3.5, 4.5) for _ in range(1 + k)]  # FV, then the TVs in road order
    return {"av_speed": av_speed, "fv_gap": fv_gap, "fv_speed": fv_speed, "tv_gap": gaps,
            "tv_speed": speeds, "tv_reaction_time": reactions, "tv_intention": intentions,
            "tv_svo_deg": svos, "fv_delta": deltas[0], "tv_delta": deltas[1:]}


@pytest.mark.parametrize("k", [1, 3])
def test_highway_stream_draws_and_spawn(k):
    """The extra TVs' draws come after the first TV's (intention, SVO, headway z, speed, reaction per
    TV), then the deltas in road order; TV j spawns at its headway behind TV j-1."""
    config = {"tv_headway_sigma": 0.8}
    env = LaneChangeEnv({**config, "tv_count": k})
    for seed in (0, 1, 2):
        env.reset(seed=seed)
        ref = _replayed_reset(seed, k, config)
        sc = {key: list(np.atleast_1d(v)) if key in STREAM_KEYS else v
              for key, v in env.scenario.items()}
        for key, value in ref.items():
            if key == "tv_intention":
                assert sc[key] == value
            else:
                np.testing.assert_allclose(sc[key], value, rtol=0, atol=1e-9, err_msg=key)
        x0 = env.vehicle.position[0]
        assert len(env.tvs) == k and env.tv is env.tvs[0]
        np.testing.assert_allclose([x0 - tv.position[0] for tv in env.tvs], ref["tv_gap"], atol=1e-9)
        assert {tv.lane_index[2] for tv in env.tvs} == {env.tv_lane}
        assert [tv.params.intention for tv in env.tvs] == ref["tv_intention"]
        assert [tv.params.svo_deg for tv in env.tvs] == pytest.approx(ref["tv_svo_deg"])


def test_one_tv_is_todays_scenario():
    """tv_count = 1: the same draws, the same scenario dict and trace columns as a single-TV scenario."""
    env = LaneChangeEnv({})
    env.reset(seed=5)
    assert sorted(env.scenario) == sorted(
        ["tv_intention", "tv_svo_deg", "tv_reaction_time", "av_speed", "fv_gap", "fv_speed",
         "tv_gap", "tv_speed", "fv_delta", "tv_delta"])
    assert isinstance(env.scenario["tv_gap"], float)
    assert list(env.frame_log()[0])[-1] == "tv_need" and len(env.frame_log()[0]) == 26


def test_stream_trace_and_infos_on_highway():
    env = LaneChangeEnv({"tv_count": 3})
    _, info = env.reset(seed=3)
    row = env.frame_log()[0]
    for j in (1, 2):
        assert row[f"tv{j}_x"] == env.tvs[j].position[0]
        assert row[f"tv{j}_need"] == 0.0
    assert info["tv_intention"] == env.tv_intentions[0] == env.scenario["tv_intention"][0]
    assert info["tv_intentions"] == ",".join(env.scenario["tv_intention"])
    assert info["follower_intention"] == "none"


def test_check_scenarios_names_key_and_shape():
    c = cfg.make_config({"tv_count": 3})
    sc = sample_scenarios(c, np.random.default_rng(0), 4)
    assert sc["tv_gap"].shape == (4, 3) and sc["fv_gap"].shape == (4,)
    check_scenarios(sc, 4, 3)
    with pytest.raises(ValueError, match=r"'tv_speed' has shape \(4,\); expected \(4, 3\)"):
        check_scenarios({**sc, "tv_speed": np.zeros(4)}, 4, 3)
    with pytest.raises(ValueError, match=r"'fv_gap' has shape \(4, 3\); expected \(4,\)"):
        check_scenarios({**sc, "fv_gap": np.zeros((4, 3))}, 4, 3)
    bad = sc["tv_intention"].copy()
    bad[2, 1] = "kind"
    with pytest.raises(ValueError, match="tv_intention.*kind"):
        check_scenarios({**sc, "tv_intention": bad}, 4, 3)
    one = sample_scenarios(cfg.make_config({}), np.random.default_rng(0), 4)
    with pytest.raises(ValueError, match=r"'tv_gap' has shape \(4, 3\); expected \(4,\)"):
        check_scenarios({**one, "tv_gap": np.zeros((4, 3))}, 4, 1)


def test_batch_stream_infos_and_follower():
    """follower_intention: the intention of the nearest TV behind the AV when the lane change
    completes (hand-built: TV 0 ahead, TV 1 behind, the AV already in the target lane)."""
    sim = BatchSimulator(2, {"tv_count": 2})
    c = sim.config
    sc = sample_scenarios(c, np.random.default_rng(0), 2)
    sc["tv_intention"] = np.array([["passing", "yielding"], ["yielding", "passing"]], dtype=object)
    sim.reset(np.arange(2), sc)
    info = sim.info(sim.reward_terms())
    assert info["tv_intentions"].tolist() == ["passing,yielding", "yielding,passing"]
    assert info["follower_intention"].tolist() == ["none", "none"]
    assert info["tv_intention"].tolist() == ["passing", "yielding"]
    s = sim.state
    s.x[:, 2:] = s.x[:, [0]] + np.array([[15.0, -25.0], [-30.0, -10.0]])
    s.y[:, 0] = 4.0 * sim.tv_lane + 0.5  # within 1 m of the target lane's centre
    sim.step(np.array([1, 1]))
    info = sim.info(sim.reward_terms())
    assert info["lane_change_completed"].all()
    assert info["follower_intention"].tolist() == ["yielding", "passing"]  # TV 1 in both


def test_batch_stream_resets_and_streams():
    env = BatchVectorEnv(3, {"tv_count": 4}, seed=0)
    obs, info = env.reset()
    assert env.sim.state.x.shape == (3, 6) and env.sim.state.percepts.shape[2] == 4
    assert obs.shape == (3, 3, 4)
    assert all(len(s.split(",")) == 4 for s in info["tv_intentions"])
    for _ in range(40):  # autoresets draw the stream's 28 uniforms per episode
        env.step(np.ones(3, dtype=np.int64))
    assert env._streams.buf.shape[2] == 10 + 6 * 3
