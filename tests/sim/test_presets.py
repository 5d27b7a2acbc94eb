"""The presets reproduce the paper's case studies (Section VII) exactly."""

from __future__ import annotations

import pytest

from tests.sim.helpers import make_env


@pytest.mark.parametrize(("preset", "intention", "tv_speed"),
                         [("paper-case-1", "yielding", 42.0), ("paper-case-2", "passing", 40.0)])
def test_initial_state(preset, intention, tv_speed):
    env = make_env(preset=preset)
    _, info = env.reset(seed=123)
    base = env.unwrapped
    av, fv, tv = base.vehicle, base.fv, base.tv
    assert info["tv_intention"] == intention
    assert av.position.tolist() == [80.0, 8.0] and av.speed == 30.0  # rightmost of 3 lanes
    assert fv.position.tolist() == [130.0, 8.0] and fv.speed == 25.0
    assert tv.position.tolist() == [70.0, 4.0] and tv.speed == tv_speed
    assert av.lane_index[2] == 2 and tv.lane_index[2] == 1
    assert av.LENGTH == fv.LENGTH == tv.LENGTH == 5.0 and av.WIDTH == tv.WIDTH == 2.0


def test_speed_cap_allows_paper_speeds():
    env = make_env(preset="paper-case-1", tv_intention="passing", tv_svo_deg=0.0)
    env.reset(seed=0)
    tv = env.unwrapped.tv
    for _ in range(4):
        env.step(1)
    assert tv.speed > 40.0  # a 42 m/s passer is not clipped to highway-env's 40 m/s


def test_the_new_presets_hold_their_documented_values():
    """Against the NGSIM numbers quoted in docs/scenario.md ("Presets"), typed by hand."""
    from socialdrive.sim.config import DEFAULTS, make_config

    paper = make_config({"preset": "paper"})
    assert {k: v for k, v in paper.items() if k != "preset"} == \
        {k: v for k, v in make_config().items() if k != "preset"}
    inter = make_config({"preset": "interactive"})
    assert (inter["tv_count"], inter["tv_passer_max_decel"], inter["tv_passer_delayed_leader"],
            inter["tv_reaction_time"], inter["tv_max_decel"]) == (1, 2.5, True, [0.5, 1.5], 3.25)
    dense = make_config({"preset": "dense"})
    assert (dense["tv_count"], dense["tv_headway_median"], dense["tv_headway_sigma"],
            dense["tv_headway_min"], dense["av_x"]) == (4, 1.45, 0.49, 0.52, 600.0)
    assert dense["observation"] == {**DEFAULTS["observation"], "vehicles_count": 6}
    # a user's observation override is laid over the preset's, not over the defaults
    mixed = make_config({"preset": "dense", "observation": {"absolute": True}})
    assert mixed["observation"]["vehicles_count"] == 6 and mixed["observation"]["absolute"]


def test_dense_starts_the_whole_stream_on_the_road():
    """Lanes begin at x = 0 and a vehicle behind x = -5 m is on no lane: every TV of the dense
    preset starts on the road (2000 episodes; at av_x = 400 m TV 3 started behind x = 5 m in 1.2 % of them)."""
    from socialdrive.sim.batch.vector_env import BatchVectorEnv

    env = BatchVectorEnv(2000, {"preset": "dense"}, seed=3)
    env.reset()
    x = env.sim.state.x[:, 2:]
    assert x.shape == (2000, 4) and (x > 5.0).all()
    assert env.observation_space.shape[1:] == (6, 4)


@pytest.mark.parametrize("preset", ["interactive", "dense"])
def test_the_new_presets_step_alike_on_both_backends(preset):
    from tests.sim.batch.test_parity import _run_lockstep

    stats = _run_lockstep("oracle", 3, config={"preset": preset}, seed0=40)
    assert stats["lane_changes"] > 0


def test_us101_holds_the_ngsim_numbers():
    """Against results/calibration/us101_parameters.md, typed by hand: lane 5's speeds
    (p10-p90 10.42-18.01 m/s) and lognormal headways (1.42 s, sigma 0.495, p2 0.56 s), lane 6's
    speeds (12.99-20.50) and length (187.87 to 399.13 m), the followers' strongest tenth from
    d v_Vel / dt (-4.89 m/s^2) and onsets (p10 0.10, median 1.10 s); the passers kept
    assertive; the whole stream of eight starts on the road (2000 episodes)."""
    from socialdrive.sim.batch.vector_env import BatchVectorEnv
    from socialdrive.sim.config import make_config

    c = make_config({"preset": "us101"})
    lo, hi = c["tv_speed"]
    assert lo + 0.1 * (hi - lo) == pytest.approx(10.42, abs=0.2)
    assert lo + 0.9 * (hi - lo) == pytest.approx(18.01, abs=0.2)
    lo, hi = c["av_speed"]
    assert (lo + 0.1 * (hi - lo), lo + 0.9 * (hi - lo)) == pytest.approx((12.99, 20.50), abs=0.2)
    assert c["fv_speed"] == c["av_speed"]
    assert (c["tv_headway_median"], c["tv_headway_sigma"], c["tv_headway_min"]) == (1.42, 0.5, 0.56)
    assert c["av_lane_end"] - c["av_x"] == pytest.approx(399.13 - 187.87, abs=0.5)
    assert c["tv_max_decel"] == pytest.approx(4.89, abs=0.05)
    lo, hi = c["tv_reaction_time"]
    assert (lo, (lo + hi) / 2) == pytest.approx((0.0, 1.10), abs=0.05)
    assert (c["tv_passer_max_decel"], c["tv_passer_delayed_leader"]) == (2.5, True)
    assert c["av_target_speeds"][0] == 0.0 and c["observation"]["vehicles_count"] == 11
    env = BatchVectorEnv(2000, {"preset": "us101"}, seed=3)
    env.reset()
    assert (env.sim.state.x[:, 2:] > 5.0).all()
    assert env.sim.lane_end == (c["av_lane_end"], 2)
