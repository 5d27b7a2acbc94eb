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
