"""The batch backend draws its episodes' initial conditions from the highway-env backend's
distributions: its scenario sampler against `LaneChangeEnv.reset`'s draws, and both against the
configuration.

The two backends use different random streams, so only distributions can agree.  Every check is
a test at ALPHA = 0.001 on fixed seeds: the draws are deterministic, so each outcome is fixed
(no flakiness); with about 30 checks, a correct sampler had at most a 3 % chance of a fixed false
alarm at the seeds chosen, and it passes at these seeds.

Power (default config, 2000 highway resets, 40000 batch draws).  A flipped intention
comparison (`u >= p_yield`: P(yield) 0.556 instead of 0.444) moves the batch share by 0.111:
  * batch vs highway, two-proportion z-test: se = sqrt(p (1 - p) (1/2000 + 1/40000)) = 0.0114,
    z = 9.8 against a critical 3.29: power 1 - 2e-10;
  * batch vs the configured p_yield, binomial test: se = 0.0025, z = 45: power 1.
A continuous range is compared by two KS tests: batch vs highway (two samples: it detects a
CDF difference above 1.95 sqrt(1/2000 + 1/40000) = 0.045, e.g. a uniform range 9 % too wide or
shifted by 4.5 % of its width) and batch vs the configured uniform (detects 1.95 / sqrt(40000)
= 0.01).  Measured cost: a highway-env reset takes about 0.6 ms.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from highway_env.vehicle.behavior import IDMVehicle
from scipy.stats import binomtest, ks_2samp, kstest, norm, truncnorm, uniform

from socialdrive.sim import config as cfg
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.highway.env import LaneChangeEnv

ALPHA = 1e-3
CONFIGS = {
    "default": ({}, 2000),
    # every distribution moved: catches a sampler that reads a default instead of the config
    "moved": ({"p_yield": 0.8, "av_speed": [20.0, 26.0], "fv_gap": [30.0, 70.0],
               "fv_speed": [15.0, 20.0], "tv_gap": [0.0, 40.0], "tv_speed": [30.0, 35.0],
               "tv_reaction_time": [0.0, 2.0], "svo_yielding_mean": 45.0,
               "svo_yielding_std": 20.0, "svo_passing_mean": 15.0, "svo_passing_std": 8.0}, 1000),
}
BATCH_ENVS, BATCH_ROUNDS = 40, 1000
RANGES = ("av_speed", "fv_gap", "fv_speed", "tv_gap", "tv_speed", "tv_reaction_time")


@cache
def _highway(name: str) -> dict[str, np.ndarray]:
    config, n = CONFIGS[name]
    env = LaneChangeEnv(dict(config))
    rows = []
    for i in range(n):
        env.reset(seed=12345 if i == 0 else None)  # one seeded stream of resets
        rows.append(dict(env.scenario))
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


@cache
def _batch(name: str) -> dict[str, np.ndarray]:
    """The draws of reset and autoreset (`BatchVectorEnv._sample`), BATCH_ROUNDS per env."""
    vec = BatchVectorEnv(BATCH_ENVS, dict(CONFIGS[name][0]), seed=777)
    rows = np.arange(BATCH_ENVS)
    draws = [vec._sample(rows) for _ in range(BATCH_ROUNDS)]
    return {k: np.concatenate([d[k] for d in draws]) for k in draws[0]}


def _config(name: str) -> dict:
    return cfg.make_config(CONFIGS[name][0])


def _two_proportion_p(k1: int, n1: int, k2: int, n2: int) -> float:
    p = (k1 + k2) / (n1 + n2)
    z = (k1 / n1 - k2 / n2) / math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2))
    return float(2 * norm.sf(abs(z)))


@pytest.mark.parametrize("name", CONFIGS)
def test_yield_share(name):
    c, hw, b = _config(name), _highway(name), _batch(name)
    k_hw, n_hw = int((hw["tv_intention"] == cfg.YIELDING).sum()), hw["tv_intention"].size
    k_b, n_b = int((b["tv_intention"] == cfg.YIELDING).sum()), b["tv_intention"].size
    assert set(b["tv_intention"]) == set(cfg.INTENTIONS)
    assert _two_proportion_p(k_b, n_b, k_hw, n_hw) > ALPHA, (k_b / n_b, k_hw / n_hw)
    assert binomtest(k_b, n_b, c["p_yield"]).pvalue > ALPHA, (k_b / n_b, c["p_yield"])
    assert binomtest(k_hw, n_hw, c["p_yield"]).pvalue > ALPHA, (k_hw / n_hw, c["p_yield"])


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("key", RANGES)
def test_ranges(name, key):
    low, high = cfg.range_of(key, _config(name)[key])
    hw, b = _highway(name)[key], _batch(name)[key]
    assert low <= b.min() and b.max() <= high and low <= hw.min() and hw.max() <= high
    assert ks_2samp(b, hw).pvalue > ALPHA
    assert kstest(b, uniform(low, high - low).cdf).pvalue > ALPHA
    assert kstest(hw, uniform(low, high - low).cdf).pvalue > ALPHA


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("key", ["fv_delta", "tv_delta"])
def test_idm_exponents_are_stock_highway_envs(name, key):
    low, high = IDMVehicle.DELTA_RANGE
    hw, b = _highway(name)[key], _batch(name)[key]
    assert ks_2samp(b, hw).pvalue > ALPHA
    assert kstest(b, uniform(low, high - low).cdf).pvalue > ALPHA


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("intention", cfg.INTENTIONS)
def test_svo_per_intention(name, intention):
    """SVO | intention ~ normal(mean, std) clipped to [0, 90]: the clipped shares by binomial
    tests, the rest against the truncated normal (KS), and the batch against the highway draws."""
    c, hw, b = _config(name), _highway(name), _batch(name)
    mean, std = c[f"svo_{intention}_mean"], c[f"svo_{intention}_std"]
    svo_hw = hw["tv_svo_deg"][hw["tv_intention"] == intention]
    svo_b = b["tv_svo_deg"][b["tv_intention"] == intention]
    assert ks_2samp(svo_b, svo_hw).pvalue > ALPHA
    p0, p90 = norm.cdf(0.0, mean, std), norm.sf(90.0, mean, std)
    for svo in (svo_b, svo_hw):
        assert 0.0 <= svo.min() and svo.max() <= 90.0
        assert binomtest(int((svo == 0.0).sum()), svo.size, p0).pvalue > ALPHA
        assert binomtest(int((svo == 90.0).sum()), svo.size, p90).pvalue > ALPHA
    inner = svo_b[(svo_b > 0.0) & (svo_b < 90.0)]
    a, z = (0.0 - mean) / std, (90.0 - mean) / std
    assert kstest(inner, truncnorm(a, z, loc=mean, scale=std).cdf).pvalue > ALPHA


def test_forced_intention_and_fixed_values_on_both_backends():
    config = {"tv_intention": "passing", "tv_svo_deg": 30.0, "av_speed": 31.0, "tv_gap": 12.0}
    env = LaneChangeEnv(config)
    env.reset(seed=0)
    b = BatchVectorEnv(50, config, seed=0)._sample(np.arange(50))
    for key, value in (("tv_intention", "passing"), ("tv_svo_deg", 30.0), ("av_speed", 31.0),
                       ("tv_gap", 12.0)):
        assert env.scenario[key] == value
        assert (b[key] == value).all(), key


# ---------------------------------------------------------------- a stream (tv_count > 1)
#: TV j >= 1's headway floor binds in about 20 % of draws (ln(0.8 / 1.2) / 0.6 = -0.68)
STREAM = {"tv_count": 3, "p_yield": 0.6, "tv_headway_median": 1.2, "tv_headway_sigma": 0.6,
          "tv_headway_min": 0.8, "tv_speed": [30.0, 40.0]}
STREAM_RESETS, STREAM_ROUNDS = 800, 500


@cache
def _highway_stream() -> dict[str, np.ndarray]:
    env = LaneChangeEnv(dict(STREAM))
    rows = []
    for i in range(STREAM_RESETS):
        env.reset(seed=4321 if i == 0 else None)
        rows.append(dict(env.scenario))
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


@cache
def _batch_stream() -> dict[str, np.ndarray]:
    vec = BatchVectorEnv(BATCH_ENVS, dict(STREAM), seed=999)
    rows = np.arange(BATCH_ENVS)
    draws = [vec._sample(rows) for _ in range(STREAM_ROUNDS)]
    return {k: np.concatenate([d[k] for d in draws]) for k in draws[0]}


def _headways(d: dict[str, np.ndarray]) -> np.ndarray:
    """(n, k - 1) time headways of TVs 1.. behind the TV ahead, from the spawn distances."""
    from socialdrive.sim.constants import VEHICLE_LENGTH

    gaps, speeds = d["tv_gap"], d["tv_speed"]
    return (gaps[:, 1:] - gaps[:, :-1] - VEHICLE_LENGTH) / speeds[:, 1:]


def test_stream_headways():
    """h = max(min, median exp(sigma z)): the share at the floor by binomial tests, the rest
    against the lognormal above the floor (KS), and the batch against highway-env's draws."""
    c = cfg.make_config(STREAM)
    median, sigma, floor = c["tv_headway_median"], c["tv_headway_sigma"], c["tv_headway_min"]
    p_floor = norm.cdf(math.log(floor / median) / sigma)

    def above_cdf(h):
        return (norm.cdf(np.log(h / median) / sigma) - p_floor) / (1 - p_floor)

    hw, b = _headways(_highway_stream()), _headways(_batch_stream())
    assert hw.shape == (STREAM_RESETS, 2) and b.shape[1] == 2
    for j in range(2):
        assert ks_2samp(b[:, j], hw[:, j]).pvalue > ALPHA
        for h in (hw[:, j], b[:, j]):
            at_floor = np.isclose(h, floor, rtol=0, atol=1e-9)
            assert h.min() > floor - 1e-9
            assert binomtest(int(at_floor.sum()), h.size, p_floor).pvalue > ALPHA
            assert kstest(h[~at_floor], above_cdf).pvalue > ALPHA


def test_stream_extra_tvs():
    """Each extra TV's intention ~ Bernoulli(p_yield), and its SVO per intention, speed,
    reaction time and delta as highway-env draws them."""
    c, hw, b = cfg.make_config(STREAM), _highway_stream(), _batch_stream()
    for j in (1, 2):
        k_hw = int((hw["tv_intention"][:, j] == cfg.YIELDING).sum())
        k_b = int((b["tv_intention"][:, j] == cfg.YIELDING).sum())
        n_hw, n_b = hw["tv_intention"].shape[0], b["tv_intention"].shape[0]
        assert _two_proportion_p(k_b, n_b, k_hw, n_hw) > ALPHA
        assert binomtest(k_b, n_b, c["p_yield"]).pvalue > ALPHA
        assert binomtest(k_hw, n_hw, c["p_yield"]).pvalue > ALPHA
        for intention in cfg.INTENTIONS:
            sel_hw, sel_b = hw["tv_intention"][:, j] == intention, b["tv_intention"][:, j] == intention
            assert ks_2samp(b["tv_svo_deg"][sel_b, j], hw["tv_svo_deg"][sel_hw, j]).pvalue > ALPHA
        for key in ("tv_speed", "tv_reaction_time", "tv_delta"):
            assert ks_2samp(b[key][:, j], hw[key][:, j]).pvalue > ALPHA, (key, j)
        low, high = cfg.range_of("tv_speed", c["tv_speed"])
        assert kstest(b["tv_speed"][:, j], uniform(low, high - low).cdf).pvalue > ALPHA
    # the TVs' intentions are independent draws: TV 1's does not follow TV 0's
    same = (b["tv_intention"][:, 0] == b["tv_intention"][:, 1]).mean()
    p = c["p_yield"]
    assert abs(same - (p * p + (1 - p) ** 2)) < 4 * math.sqrt(0.25 / b["tv_intention"].shape[0])
