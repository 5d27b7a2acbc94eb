import math

import numpy as np
import pytest
from scipy.stats import binomtest, bootstrap

from socialdrive.agents import TABLE_I, make_agent
from socialdrive.runs.evaluate import evaluate_policy, pool_seeds, quotas, summarise
from tests.envs import FAST_ENV

HP = TABLE_I.replace(hidden=(8,))


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_the_episode_set_does_not_depend_on_the_policy(backend):
    runs = []
    for seed in (0, 1):
        agent = make_agent("DQN", (12,), 5, HP, seed=seed)
        runs.append(evaluate_policy(agent, "DQN", episodes=10, num_envs=3, backend=backend,
                                    env_config={"duration": 6}))
    assert [r["return"] for r in runs[0]] != [r["return"] for r in runs[1]]  # policies differ
    keys = [[(r["env"], r["index"], r["tv_intention"]) for r in rows] for rows in runs]
    assert keys[0] == keys[1] and len(keys[0]) == 10
    assert [len([r for r in runs[0] if r["env"] == e]) for e in range(3)] == [4, 3, 3]


def test_outcomes_add_up_and_quotas_split_evenly():
    agent = make_agent("DQN", (12,), 5, HP, seed=0)
    rows = evaluate_policy(agent, "DQN", episodes=6, num_envs=2, env_config=FAST_ENV)
    for r in rows:
        assert r["crashed"] + r["success"] + r["neither"] == 1
    assert quotas(10, 4).tolist() == [3, 3, 2, 2] and quotas(3, 5).sum() == 3


def test_summary_rates_and_intervals():
    """Rates with scipy's Wilson 95 % intervals, means with scipy's percentile bootstrap 95 %
    interval (same resamples: scipy draws `rng.integers(0, n, (n_resamples, n))` as we do)."""
    rows = [{"return": float(i) ** 1.5, "avg_speed": 20.0 + i, "crashed": i < 3,
             "success": 3 <= i < 8, "neither": i >= 8} for i in range(10)]
    s = summarise(rows, boot_seed=4)
    assert (s["collision_rate"], s["success_rate"], s["neither_rate"]) == (0.3, 0.5, 0.2)
    for name, k in (("collision_rate", 3), ("success_rate", 5), ("neither_rate", 2)):
        ci = binomtest(k, 10).proportion_ci(confidence_level=0.95, method="wilson")
        assert (s[f"{name}_lo"], s[f"{name}_hi"]) == pytest.approx((ci.low, ci.high), abs=1e-12)
    for name, key in (("avg_reward", "return"), ("avg_speed", "avg_speed")):
        x = np.array([r[key] for r in rows])
        ci = bootstrap((x,), np.mean, n_resamples=2000, method="percentile", confidence_level=0.95,
                       rng=np.random.default_rng(4), vectorized=True).confidence_interval
        assert s[name] == pytest.approx(x.mean())
        assert (s[f"{name}_lo"], s[f"{name}_hi"]) == pytest.approx((ci.low, ci.high), rel=1e-12)
    with pytest.raises(ValueError):
        summarise([])


def test_pooling_uses_the_spread_across_seeds():
    seeds = [{"episodes": 100, **{m: v for m in ("collision_rate", "success_rate",
                                                 "neither_rate", "avg_reward", "avg_speed")}}
             for v in (0.1, 0.2, 0.3)]
    p = pool_seeds(seeds)
    half = 4.302652729911275 * 0.1 / math.sqrt(3)  # t(0.975, 2) * sd / sqrt(n)
    assert p["avg_reward"] == pytest.approx(0.2)
    assert p["avg_reward_hi"] - p["avg_reward"] == pytest.approx(half)
    assert p["collision_rate_lo"] == 0.0  # clipped to [0, 1]
    assert p["episodes"] == 300
    assert pool_seeds(seeds[:1]) == seeds[0]


def test_a_greedy_policy_is_deterministic():
    agent = make_agent("DQN", (12,), 5, HP, seed=0)
    a = evaluate_policy(agent, "DQN", episodes=4, num_envs=2, env_config=FAST_ENV)
    b = evaluate_policy(agent, "DQN", episodes=4, num_envs=2, env_config=FAST_ENV)
    assert np.allclose([r["return"] for r in a], [r["return"] for r in b])
