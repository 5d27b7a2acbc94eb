"""The reward is exactly the paper's eq. (20)-(25), term by term, on random rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.sim.reward import reward_terms, total_reward
from tests.sim.helpers import make_env


def test_formula_by_hand():
    t = reward_terms(crashed=False, lanes_moved=1, lanes_count=3, on_road=True, forward_speed=25.0)
    assert t == {"r_c": 0.0, "r_rl": 0.5, "r_or": 1.5, "r_e": 0.5}
    assert total_reward(t) == pytest.approx(1.5 * (0 + 0.5 + 0.5))
    t = reward_terms(crashed=True, lanes_moved=0, lanes_count=3, on_road=True, forward_speed=35.0)
    assert total_reward(t) == pytest.approx(1.5 * (-1 + 0 + 1))
    t = reward_terms(crashed=False, lanes_moved=2, lanes_count=3, on_road=False, forward_speed=10)
    assert total_reward(t) == 0.0 and t["r_e"] == 0.0 and t["r_rl"] == 1.0
    assert reward_terms(False, 1, 2, True, 30)["r_rl"] == 1.0  # max(lanes - 1, 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reward_terms_match_state_on_random_rollouts(seed):
    env = make_env()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    base = env.unwrapped
    done = False
    while not done:
        _, reward, term, trunc, info = env.step(int(rng.integers(5)))
        done = term or trunc
        av = base.vehicle
        terms = info["reward_terms"]
        expected_e = np.clip((av.speed * np.cos(av.heading) - 20) / 10, 0, 1)
        assert terms["r_c"] == (-1.0 if av.crashed else 0.0)
        assert terms["r_rl"] == (base.start_lane - av.lane_index[2]) / 2
        assert terms["r_or"] == (1.5 if av.on_road else 0.0)
        assert terms["r_e"] == pytest.approx(expected_e, abs=1e-12)
        assert reward == pytest.approx(terms["r_or"] * (terms["r_c"] + terms["r_rl"] + terms["r_e"]))
