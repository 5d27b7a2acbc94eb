"""Step-by-step parity of the batch backend with the highway-env backend.

From the same initial state (the highway-env episode's draws injected) and the same actions,
every vehicle's position, heading and speed agree at every simulation frame, and so do the
observations, rewards, terminated/truncated, infos, interaction states and scripted policies.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from highway_env import utils as hwutils
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.kinematics import Vehicle

import socialdrive  # noqa: F401
from socialdrive.features.residual import lane_leader
from socialdrive.sim.actions import IDLE, SLOWER
from socialdrive.sim.batch.collisions import (
    clearly_separated,
    corners,
    handle_collisions,
    separating_axis,
)
from socialdrive.sim.batch.from_highway import scenarios_of
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.highway.arrays import policy_state
from socialdrive.sim.highway.env import ROLES
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.observation import OBSTACLE_ROW
from socialdrive.sim.policies import fv_too_close

TOL = 1e-6
EPISODES = 24  # highway-env episodes per test (its cost); the bounded-passer test needs more
FIELDS = ("x", "y", "heading", "speed", "acc")


def _run_lockstep(policy: str, episodes: int, config=None, seed0: int = 0):
    """Play `episodes` highway-env episodes and the batch replay side by side; assert parity."""
    config = dict(config or {})
    envs = [gym.make(ENV_ID, config=config).unwrapped for _ in range(episodes)]
    for i, e in enumerate(envs):
        e.reset(seed=seed0 + i)
    vec = BatchVectorEnv(episodes, config)
    obs_b, info_b = vec.reset(options={"scenarios": scenarios_of(envs)})
    vec.sim.record = True
    if callable(policy):  # a test-only highway-env policy: its actions drive both backends
        hw_policies, batch_policy = [policy] * episodes, None
    else:
        hw_policies = [make_policy(policy, seed=seed0 + i) for i in range(episodes)]
        batch_policy = None if policy == "random" else make_batch_policy(policy)
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(obs_b[i], e.observation_type.observe())
    first = [e.frame_log()[0] for e in envs]  # each episode's frame 0
    live = np.ones(episodes, dtype=bool)
    stats = {"collisions": 0, "lane_changes": 0, "fv_lane_changes": 0, "truncated": 0, "reached": 0,
             "frames": 0, "tv_min_acc": 0.0, "followers": set(), "leaders": set(),
             "obstacle_rows": 0}  # steps whose observation shows the obstacle
    merged: dict[int, int | None] = {}
    while live.any():
        actions = np.array([hw_policies[i](e) if live[i] else 1 for i, e in enumerate(envs)])
        if batch_policy is not None:  # the vectorised policy decides the same on the same states
            np.testing.assert_array_equal(batch_policy(vec.sim)[live], actions[live])
        starts = [len(e.trace) for e in envs]
        results = [e.step(int(a)) if live[i] else None for i, (e, a) in enumerate(zip(envs, actions, strict=True))]
        obs_b, rew_b, term_b, trunc_b, info_b = vec.step(actions)
        frames = vec.sim.frame_records
        final = info_b.get("_final_obs", np.zeros(episodes, dtype=bool))
        for i in np.flatnonzero(live):
            e = envs[i]
            log = e.frame_log(starts[i])
            assert len(log) == len(frames)
            roles = (*ROLES, *(f"tv{j}" for j in range(1, len(e.tvs))))  # a stream's TVs 1..k-1
            assert frames[0]["x"].shape[1] == len(roles)
            for f, row in enumerate(log):
                for k, role in enumerate(roles):
                    for field in FIELDS:
                        got = frames[f]["heading" if field == "heading" else field][i, k]
                        assert abs(got - row[f"{role}_{field}"]) <= TOL, (i, f, role, field)
                    assert frames[f]["lane"][i, k] == row[f"{role}_lane"]
                assert abs(frames[f]["tv_need"][i] - row["tv_need"]) <= TOL
                for j, role in enumerate(roles[2:]):
                    assert abs(frames[f]["need"][i, j] - row[f"{role}_need"]) <= TOL, (i, f, role)
                stats["tv_min_acc"] = min(stats["tv_min_acc"], row["tv_acc"])
            stats["frames"] += len(log)
            obs_h, rew_h, term_h, trunc_h, info_h = results[i]
            if info_h["lane_change_completed"] and i not in merged:  # which TV it merged in front of
                f = next(f for f in range(len(log)) if frames[f]["lane_change_completed"][i])
                xs = [log[f][f"{role}_x"] for role in roles[2:]]
                behind = [j for j, x in enumerate(xs) if x < log[f]["av_x"]]
                merged[i] = max(behind, key=lambda j: xs[j]) if behind else None
                assert info_h["follower_intention"] == (
                    "none" if merged[i] is None else e.tv_intentions[merged[i]])
            ended = term_h or trunc_h
            assert bool(final[i]) == ended
            o = info_b["final_obs"][i] if ended else obs_b[i]
            inf = info_b["final_info"] if ended else info_b
            np.testing.assert_allclose(o, obs_h, rtol=0, atol=TOL)
            # the vehicle (or the lane end's obstacle, OBSTACLE_ROW) each row shows
            np.testing.assert_array_equal(inf["obs_rows"][i], info_h["obs_rows"])
            stats["obstacle_rows"] += int((info_h["obs_rows"] == OBSTACLE_ROW).any())
            assert rew_b[i] == pytest.approx(rew_h, abs=TOL)
            assert (term_b[i], trunc_b[i]) == (term_h, trunc_h)
            for key in ("crashed", "lane_change_completed", "success", "tv_intention", "tv_ahead",
                        "reached_destination", "action", "tv_intentions", "follower_intention"):
                assert inf[key][i] == info_h[key], key
            assert inf["speed"][i] == pytest.approx(info_h["speed"], abs=TOL)
            for key, value in info_h["reward_terms"].items():
                assert inf["reward_terms"][key][i] == pytest.approx(value, abs=TOL), key
            k = len(roles) - 2  # tv_count: a stream's tv_* interaction entries are (N, k)
            for key, value in info_h["interaction"].items():  # info / final_info, both backends
                assert inf["interaction"][key].shape == ((episodes,) if k == 1 or key[:3] == "av_"
                                                         else (episodes, k)), key
                assert np.shape(value) == (() if k == 1 or key[:3] == "av_" else (k,)), key
                np.testing.assert_allclose(inf["interaction"][key][i], value, rtol=0, atol=TOL)
            if not ended:
                state = vec.interaction_state()
                prev, last = e.frame_log(-2)
                for key, field, row in (("x", "x", last), ("x_prev", "x", prev),
                                        ("v", "speed", last), ("a", "acc", last)):
                    assert state[f"av_{key}"][i] == pytest.approx(row[f"av_{field}"], abs=TOL)
                    want = [row[f"{role}_{field}"] for role in roles[2:]]  # TV j in column j
                    got = np.atleast_1d(state[f"tv_{key}"][i])
                    np.testing.assert_allclose(got, want, rtol=0, atol=TOL, err_msg=key)
                _check_res_inputs(state, i, first[i], last, roles, stats)
            else:
                live[i] = False
                stats["followers"].add(info_h["follower_intention"])
                stats["collisions"] += info_h["crashed"]
                stats["lane_changes"] += info_h["lane_change_completed"]
                stats["truncated"] += trunc_h
                stats["reached"] += info_h["reached_destination"]
                stats["fv_lane_changes"] += any(r["fv_lane"] != first[i]["fv_lane"]
                                                for r in e.frame_log())
    stats["merged_in_front_of"] = set(merged.values())  # TV indices (None: no TV behind)
    stats["envs"] = envs  # the highway-env episodes, at their end
    return stats


def _check_res_inputs(state, i, first, last, roles, stats):
    """RES's online inputs of env i (batch `interaction_state()`) against the highway frame log:
    each TV's leader by `features.residual.lane_leader` over every other vehicle of the last
    frame (`last`), its first-frame speed from frame 0 (`first`)."""
    for j, role in enumerate(roles[2:]):
        col = (i,) if len(roles) == 3 else (i, j)
        has, gap, lead_v = lane_leader(
            np.array([last[f"{role}_x"]]), np.array([last[f"{role}_lane"]]),
            np.array([[last[f"{r}_x"] for r in roles]]),
            np.array([[last[f"{r}_speed"] for r in roles]]),
            np.array([[last[f"{r}_lane"] for r in roles]]))
        assert state["tv_has_leader"][col] == float(has[0]), (i, role)
        np.testing.assert_allclose(state["tv_leader_gap"][col], gap[0], rtol=0, atol=TOL)
        np.testing.assert_allclose(state["tv_leader_v"][col], lead_v[0], rtol=0, atol=TOL)
        assert state["tv_v0"][col] == pytest.approx(first[f"{role}_speed"], abs=TOL)
        if has[0]:  # which vehicle leads (for the tests' coverage)
            stats["leaders"].add(next(r for r in roles if r != role
                                      and last[f"{r}_lane"] == last[f"{role}_lane"]
                                      and abs(last[f"{r}_x"] - last[f"{role}_x"] - gap[0]) < TOL))
        else:
            stats["leaders"].add(None)


def test_step_parity_merge():
    stats = _run_lockstep("merge", EPISODES)
    assert stats["lane_changes"] > EPISODES // 2
    assert {None, "av"} <= stats["leaders"]  # RES's inputs seen with and without a leader


def test_step_parity_cautious():
    stats = _run_lockstep("cautious", EPISODES)
    assert stats["lane_changes"] > 0


def test_step_parity_oracle():
    stats = _run_lockstep("oracle", EPISODES)
    assert stats["lane_changes"] > EPISODES // 2


def test_step_parity_keep():
    stats = _run_lockstep("keep", EPISODES)
    assert stats["reached"] > 0 and stats["lane_changes"] == 0


def test_step_parity_random_with_collisions_and_lane_changes():
    stats = _run_lockstep("random", EPISODES)
    assert stats["collisions"] > 0 and stats["lane_changes"] > 0


def test_step_parity_assertive_passers():
    """Passing TVs bounded at 2 m/s^2: both backends agree step by step with the bound active."""
    config = {"tv_intention": "passing", "tv_passer_max_decel": 2.0, "tv_gap": [5.0, 15.0]}
    stats = _run_lockstep("merge", 36, config=config, seed0=300)  # 24: the bound never bites
    assert stats["lane_changes"] > 36 // 2
    assert stats["tv_min_acc"] == pytest.approx(-2.0, abs=TOL)  # the bound bites, and holds


def test_step_parity_passers_react_late():
    """Passing TVs that follow the cut-in AV only `tv_reaction_time` late, and bounded."""
    config = {"tv_intention": "passing", "tv_passer_max_decel": 3.0, "tv_passer_delayed_leader": True,
              "tv_gap": [5.0, 15.0], "tv_reaction_time": [0.5, 1.5]}
    stats = _run_lockstep("merge", EPISODES, config=config, seed0=400)
    assert stats["lane_changes"] > EPISODES // 2 and stats["collisions"] > 0


def _cut_in(env) -> int:
    """Overtake the FV on the left, cut back in 12 m ahead of it and brake: the FV's MOBIL reacts."""
    av, fv = env.vehicle, env.fv
    if av.target_lane_index[2] == env.start_lane and av.position[0] < fv.position[0]:
        return 0
    if av.position[0] < fv.position[0] + 12:
        return 3
    return 2 if av.target_lane_index[2] != env.start_lane else 4


def test_step_parity_fv_lane_changes():
    """An AV cutting in ahead of a slow FV makes the FV's MOBIL change lanes (and some collide)."""
    config = {"fv_speed": [12.0, 20.0], "fv_gap": [10.0, 20.0], "tv_gap": [40.0, 60.0],
              "tv_speed": [20.0, 30.0], "tv_reaction_time": [0.0, 1.5]}
    stats = _run_lockstep(_cut_in, EPISODES, config=config, seed0=1000)
    assert stats["fv_lane_changes"] > 0 and stats["collisions"] > 0


def _hw_collide(states, dt):
    road = Road(network=RoadNetwork.straight_road_network(3, speed_limit=None))
    vs = [Vehicle(road, [x, y], h, v) for x, y, h, v in states]
    road.vehicles.extend(vs)
    for i, a in enumerate(vs):
        for b in vs[i + 1:]:
            a.handle_collisions(b, dt)
    return vs


def _check_collisions_on_random_boxes(seed: int, n: int, size: int, x_span: float) -> None:
    """`n` random close boxes of `size` vehicles: crashes and impacts as highway-env's."""
    rng = np.random.default_rng(seed)
    dt = 0.1
    x = rng.uniform(0, x_span, size=(n, size))
    y = rng.uniform(0, 4, size=(n, size))
    h = rng.normal(0, 0.4, size=(n, size))
    v = rng.uniform(0, 40, size=(n, size))
    crashed = np.zeros((n, size), dtype=bool)
    impact = np.zeros((n, size, 2))
    has_impact = np.zeros((n, size), dtype=bool)
    handle_collisions(x, y, np.cos(h), np.sin(h), v, crashed, impact, has_impact, dt)
    kinds = set()
    for r in range(n):
        vs = _hw_collide(list(zip(x[r], y[r], h[r], v[r], strict=True)), dt)
        for k, veh in enumerate(vs):
            assert crashed[r, k] == veh.crashed
            assert has_impact[r, k] == (veh.impact is not None)
            if veh.impact is not None:
                np.testing.assert_allclose(impact[r, k], veh.impact, rtol=0, atol=1e-12)
            kinds.add((veh.crashed, veh.impact is not None))
    assert kinds == {(False, False), (True, True), (False, True)}


def test_collision_parity_on_random_boxes():
    """The separating-axis test and the impacts agree with highway-env on random close boxes."""
    _check_collisions_on_random_boxes(seed=0, n=400, size=3, x_span=9.0)


def test_separating_axis_is_highway_envs_polygon_test():
    """Our port against `utils.are_polygons_intersecting` itself, on highway-env's own polygons
    (`RoadObject.polygon`) of random close boxes with random displacements; and the pre-filter
    `clearly_separated` only ever skips pairs that the stock test calls apart."""
    rng = np.random.default_rng(3)
    m = 3000
    road = Road(network=RoadNetwork.straight_road_network(3, speed_limit=None))
    xa, ya, xb, yb = (rng.uniform(0, 8, m), rng.uniform(0, 4, m), rng.uniform(0, 8, m),
                      rng.uniform(0, 4, m))
    ha, hb = rng.normal(0, 0.5, m), rng.uniform(-np.pi, np.pi, m)
    da, db = rng.normal(0, 1.5, (m, 2)), rng.normal(0, 1.5, (m, 2))
    ax, ay = corners(xa, ya, np.cos(ha), np.sin(ha))
    bx, by = corners(xb, yb, np.cos(hb), np.sin(hb))
    hit, will, translation = separating_axis(ax, ay, bx, by, da, db)
    skip = clearly_separated(xb - xa, yb - ya, np.cos(ha), np.sin(ha), np.cos(hb), np.sin(hb),
                             da[:, 0] - db[:, 0], da[:, 1] - db[:, 1])
    seen = set()
    for i in range(m):
        pa = Vehicle(road, [xa[i], ya[i]], ha[i], 0.0).polygon()
        pb = Vehicle(road, [xb[i], yb[i]], hb[i], 0.0).polygon()
        np.testing.assert_allclose(np.c_[ax[i], ay[i]], pa[:-1], rtol=0, atol=1e-12)
        ref_hit, ref_will, ref_translation = hwutils.are_polygons_intersecting(pa, pb, da[i], db[i])
        assert (hit[i], will[i]) == (ref_hit, ref_will), i
        if ref_will:
            np.testing.assert_allclose(translation[i], ref_translation, rtol=0, atol=1e-12)
        if skip[i]:
            assert not ref_hit and not ref_will, i
        seen.add((bool(ref_hit), bool(ref_will), bool(skip[i])))
    assert seen == {(True, True, False), (False, True, False), (False, False, False),
                    (False, False, True)}


@pytest.mark.parametrize("obs", [
    {"features": ["presence", "x", "y", "vx", "vy"], "vehicles_count": 5, "see_behind": False},
    {"features": ["x", "vx"], "vehicles_count": 2, "absolute": True, "normalize": False},
    {"vehicles_count": 1, "clip": False},
])
def test_step_parity_observation_options(obs):
    _run_lockstep("random", 8, config={"observation": obs}, seed0=500)


@pytest.mark.parametrize("lanes", [2, 4])
def test_step_parity_other_lane_counts(lanes):
    stats = _run_lockstep("random", 12, config={"lanes_count": lanes}, seed0=700)
    assert stats["lane_changes"] > 0


#: a dense stream in which the AV meets several TVs: it merges in front of TV 0 or of TV 1
STREAM = {"tv_gap": [0.0, 20.0], "tv_speed": [28.0, 34.0], "av_speed": [26.0, 30.0],
          "tv_headway_median": 0.8, "tv_headway_min": 0.3}


@pytest.mark.parametrize("tv_count", [2, 4])
@pytest.mark.parametrize("policy", ["merge", "keep", "random", "cautious", "oracle"])
def test_step_parity_stream(policy, tv_count):
    """A stream of TVs: every vehicle, the TVs' needs, the observations and infos agree step by
    step (also `tv_intentions` and `follower_intention`)."""
    episodes = 3 if policy == "keep" else 4
    stats = _run_lockstep(policy, episodes, config={"tv_count": tv_count, **STREAM},
                          seed0={"random": 804, "oracle": 830}.get(policy, 800))
    assert stats["leaders"] & {"tv", "tv1", "tv2"}  # RES's leader: a TV ahead in the stream
    if policy == "keep":
        assert stats["lane_changes"] == 0 and stats["followers"] == {"none"}
    else:
        assert stats["lane_changes"] > 0
        assert stats["merged_in_front_of"] & {1, 2, 3}  # into a gap behind TV 0
    if policy == "random":
        assert stats["collisions"] > 0


def test_step_parity_stream_of_assertive_passers():
    """Bounded, late-reacting passers in a stream of three: the per-TV delayed leader holds."""
    config = {**STREAM, "tv_count": 3, "tv_intention": "passing", "tv_passer_max_decel": 3.0,
              "tv_passer_delayed_leader": True, "tv_reaction_time": [0.5, 1.5]}
    stats = _run_lockstep("merge", 4, config=config, seed0=900)
    assert stats["lane_changes"] > 0 and stats["followers"] <= {"passing", "none"}


def test_collision_parity_on_random_boxes_of_a_stream():
    """Five vehicles (a stream of three TVs): all ten pairs in highway-env's road order, a later
    pair's impact overwriting an earlier one's."""
    _check_collisions_on_random_boxes(seed=1, n=200, size=5, x_span=12.0)




#: a lane end 160 m ahead of the AV at congested speeds; the FV (ahead, slower) merges left by
#: MOBIL once the obstacle slows it; a DiscreteMetaAction set point of 0 lets the AV stop
LANE_END = 260.0
LANE_END_CONFIG = {"av_x": 100.0, "av_lane_end": LANE_END, "av_speed": [10.0, 14.0],
                   "av_target_speeds": [0.0, 5.0, 10.0, 15.0], "fv_gap": [20.0, 40.0],
                   "fv_speed": [8.0, 12.0], "tv_gap": [40.0, 80.0], "tv_speed": [10.0, 14.0],
                   "duration": 25.0}
#: the AV's centre when its front bumper touches the obstacle's rear face (a 2 m box centred at
#: the lane end): where highway-env's impact puts a vehicle that runs into it
AT_OBSTACLE = LANE_END - 1.0 - 2.5


def _stop_before_lane_end(env) -> int:
    """SLOWER from 45 m before the lane end on (down to the set point 0), IDLE before."""
    return 4 if env.vehicle.position[0] > LANE_END - 45 else 1


def test_step_parity_lane_end_av_stops_before_it():
    """The AV brakes to a stop before the obstacle: it stands, uncrashed, in its lane, short of
    the obstacle, to the episode's end (truncated, no lane change: the outcome neither)."""
    stats = _run_lockstep(_stop_before_lane_end, 6, config=LANE_END_CONFIG, seed0=1100)
    assert stats["truncated"] == 6 and stats["collisions"] == 0 and stats["lane_changes"] == 0
    assert stats["obstacle_rows"] > 0  # the observations compared above show the lane end
    for e in stats["envs"]:
        assert e.vehicle.speed < 0.05 and e.vehicle.position[0] < AT_OBSTACLE - 5
        assert e.vehicle.lane_index[2] == e.start_lane
        # the stopped AV sees the obstacle (hand-worked): one row, its x, y relative to the AV,
        # its speed 0 less the AV's, on highway-env's ranges (x +-200 m, y +-12 m, v +-80 m/s)
        obs = e.observation_type.observe()
        (r,) = np.flatnonzero(e.observation_type.rows == OBSTACLE_ROW)
        (x, y), (vx, vy) = e.vehicle.position, e.vehicle.velocity
        want = [(LANE_END - x) / 200, (8.0 - y) / 12, (0.0 - vx) / 80, (0.0 - vy) / 80]
        np.testing.assert_allclose(obs[r], want, rtol=1e-6, atol=1e-7)


def test_step_parity_lane_end_av_hits_it():
    """The AV holds its speed (IDLE) into the obstacle, the FV having merged left: every episode
    ends in a collision with the obstacle, the AV's centre where highway-env's impact leaves a
    box touching it (hand-worked: lane end - 1 m - 2.5 m)."""
    stats = _run_lockstep(lambda env: 1, 6, config=LANE_END_CONFIG, seed0=1100)
    assert stats["collisions"] == 6 and stats["fv_lane_changes"] == 6
    assert stats["obstacle_rows"] > 0
    for e in stats["envs"]:
        assert e.vehicle.crashed and e.vehicle.position[0] == pytest.approx(AT_OBSTACLE, abs=1e-9)
        assert not e.fv.crashed


def test_step_parity_lane_end_av_merges_before_it():
    """The gap rule merges before the lane end into a stream of three TVs: every AV changes
    lanes, and all but one drive on past the lane end; that one (seed 1105) rear-ends the FV,
    which had merged ahead of it, 55 m short of the obstacle."""
    stats = _run_lockstep("merge", 6, config={**LANE_END_CONFIG, "tv_count": 3}, seed0=1100)
    assert stats["lane_changes"] == 6 and stats["collisions"] == 1
    assert stats["obstacle_rows"] > 0
    beyond = [e.vehicle.position[0] > LANE_END for e in stats["envs"]]
    assert beyond == [True] * 5 + [False]
    assert stats["envs"][5].fv.crashed and stats["envs"][5].vehicle.position[0] < LANE_END - 50



@pytest.mark.parametrize(("config", "episodes"), [
    ({"tv_gap": [-20.0, -2.0]}, 6),  # one TV, ahead of the AV at the start
    ({"preset": "us101", "tv_gap": [-75.0, 25.0]}, 3),  # the AV beside the stream's TVs 0-3
])
def test_step_parity_tvs_ahead_at_the_start(config, episodes):
    """A negative `tv_gap` puts TV 0 (and with a stream the TVs nearest it) ahead of the AV at
    the start, as in NGSIM's merges, where the merging car has target-lane traffic ahead and
    behind: both backends agree step by step. Hand-checked start: TV 0's centre at av_x -
    tv_gap, ahead of the AV."""
    stats = _run_lockstep("merge", episodes, config=config, seed0=2000)
    envs = stats["envs"]
    ahead = [e.scenario["tv_gap"] if np.ndim(e.scenario["tv_gap"]) == 0 else e.scenario["tv_gap"][0]
             for e in envs]
    assert all(g < 0 for g in ahead) if "preset" not in config else any(g < 0 for g in ahead)
    assert stats["lane_changes"] > 0
    if "preset" in config:  # the AV merged behind TVs that started ahead of it
        assert stats["merged_in_front_of"] - {None, 0}
    e = envs[0]
    e.reset(seed=2000)  # the start, by hand: TV 0's centre -tv_gap ahead of the AV's
    assert e.tvs[0].position[0] == pytest.approx(e.vehicle.position[0] - ahead[0], abs=1e-9)
    assert e.tvs[0].position[0] > e.vehicle.position[0]


def _blind_to_the_lane_end(env) -> int:
    """A test-only policy: `keep` as it was before the rules knew the lane end (SLOWER behind a
    too-close FV only), so that the AV runs into the obstacle."""
    return SLOWER if fv_too_close(policy_state(env))[0] else IDLE


@pytest.mark.parametrize("policy", ["merge", "keep", "blind"])
def test_step_parity_us101(policy):
    """The `us101` preset (a lane end 211 m ahead, eight TVs at NGSIM's speeds and headways):
    seeded episodes in lockstep; `blind` (the FV rule only) runs into the obstacle, `keep`
    stops before it (the FV rule toward the lane end), `merge` changes lanes."""
    stats = _run_lockstep(_blind_to_the_lane_end if policy == "blind" else policy, 3,
                          config={"preset": "us101"}, seed0=1300)
    assert stats["obstacle_rows"] > 0  # the lane end is a row of the observations compared
    if policy == "blind":
        assert stats["lane_changes"] == 0 and stats["collisions"] == 3
        assert all(e.vehicle.position[0] == pytest.approx(e.config["av_lane_end"] - 3.5, abs=1e-9)
                   for e in stats["envs"])
    elif policy == "keep":  # stopped short of the obstacle's rear face (end - 1 m), no crash
        assert stats["lane_changes"] == 0 and stats["collisions"] == 0
        for e in stats["envs"]:
            front = e.vehicle.position[0] + 2.5
            assert e.config["av_lane_end"] - 1.0 - 15.0 < front < e.config["av_lane_end"] - 1.0
            assert e.vehicle.speed == pytest.approx(0.0, abs=0.05)
    else:
        assert stats["lane_changes"] > 0
