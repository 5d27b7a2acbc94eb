"""Target vehicles yield or pass according to their hidden intention (rates over seeded episodes)."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.features.interaction import interaction_features
from socialdrive.sim import tv_model
from socialdrive.sim.config import make_config
from socialdrive.sim.episodes import run_episode
from socialdrive.sim.highway.policies import make_policy
from tests.sim.helpers import make_env

EPISODES = 40
# the three tests of `merge_outcomes` (80 highway-env episodes, ~7 s) in one pytest-xdist
# worker (`make test`'s `--dist loadgroup`): spread over two, each computed the fixture
pytestmark = pytest.mark.xdist_group("target_vehicle_outcomes")


@pytest.fixture(scope="module")
def merge_outcomes():
    out = {}
    for intention in ("yielding", "passing"):
        env = make_env(tv_intention=intention)
        out[intention] = [run_episode(env, make_policy("merge"), seed=s) for s in range(EPISODES)]
    return out


def test_yielders_let_the_merging_av_in(merge_outcomes):
    eps = merge_outcomes["yielding"]
    merged_ahead_safely = np.mean([o.merged_ahead_of_tv and not o.crashed for o in eps])
    assert merged_ahead_safely >= 0.55, merged_ahead_safely
    assert np.mean([o.crashed for o in eps]) <= 0.1


def test_passers_do_not(merge_outcomes):
    eps = merge_outcomes["passing"]
    tv_went_first = np.mean([o.crashed or not o.merged_ahead_of_tv for o in eps])
    assert tv_went_first >= 0.75, tv_went_first


def test_same_initial_conditions_either_outcome(merge_outcomes):
    """Same seed = same initial state; the intention alone changes who goes first."""
    differs = [y.merged_ahead_of_tv != p.merged_ahead_of_tv
               for y, p in zip(merge_outcomes["yielding"], merge_outcomes["passing"], strict=True)]
    assert np.mean(differs) >= 0.4


def _mean_svo(env, seed):
    env.reset(seed=seed)
    base = env.unwrapped
    for _ in range(10):  # 5 s of interaction, the AV keeping its lane and speed
        env.step(1)
    log = base.frame_log()
    f = interaction_features(
        np.array([r["av_x"] for r in log]), np.array([r["av_speed"] for r in log]),
        np.array([r["av_acc"] for r in log]), np.array([r["tv_x"] for r in log]),
        np.array([r["tv_speed"] for r in log]), np.array([r["tv_acc"] for r in log]))
    return float(np.mean(f["SVO"][5:]))  # after the TV's reaction time


def test_svo_from_motion_differs_between_classes():
    fixed = dict(av_speed=30.0, fv_gap=50.0, fv_speed=25.0, tv_gap=10.0, tv_speed=41.0)
    yield_svo = [_mean_svo(make_env(tv_intention="yielding", **fixed), s) for s in range(10)]
    pass_svo = [_mean_svo(make_env(tv_intention="passing", **fixed), s) for s in range(10)]
    assert min(yield_svo) > max(pass_svo), (yield_svo, pass_svo)
    assert np.mean(yield_svo) - np.mean(pass_svo) > 5.0


def test_svo_acceleration_is_the_utility_maximiser():
    rng = np.random.default_rng(0)
    for _ in range(50):
        phi, a_self, a_other, kappa = rng.uniform(0, 90), rng.normal(), rng.normal(), 2.0
        grid = np.linspace(-10, 10, 200001)
        p = np.deg2rad(phi)
        u = -np.cos(p) * (grid - a_self) ** 2 - kappa * np.sin(p) * (grid - a_other) ** 2
        best = grid[np.argmax(u)]
        got = tv_model.svo_acceleration(phi, a_self, a_other, other_weight=kappa)
        assert abs(best - got) < 1e-3


def test_tv_keeps_idm_safety_and_ignores_av_without_need():
    config = make_config()
    a_idm = np.array([-3.0, 0.5, 2.0])
    for phi in (0.0, 45.0, 90.0):
        p = tv_model.TVParams.from_config(config, "yielding", phi, 0.5)
        a = tv_model.tv_acceleration(p, a_idm, 1.0, -5.0, -10.0, 5.0)
        assert np.all(a <= a_idm + 1e-12)
        np.testing.assert_allclose(tv_model.tv_acceleration(p, a_idm, 0.0, 3.0, -10.0, 5.0), a_idm)
