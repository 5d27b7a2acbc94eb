"""The random draws of N episodes' initial conditions, vectorised (or injected).

The same distributions as `LaneChangeEnv._reset`: intention ~ Bernoulli(p_yield) unless forced,
SVO ~ the class-conditional normal clipped to [0, 90] unless fixed, the range keys uniform, IDM's
exponent delta of the FV and the TV uniform in IDMVehicle.DELTA_RANGE.  The MOBIL timers are
highway-env's deterministic function of the initial position unless given.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim import config as cfg
from socialdrive.sim.driver_models import DELTA_RANGE

#: the keys of a scenario (LaneChangeEnv.scenario's), each an array of shape (N,)
SCENARIO_KEYS = ("tv_intention", "tv_svo_deg", "tv_reaction_time", "av_speed", "fv_gap",
                 "fv_speed", "tv_gap", "tv_speed", "fv_delta", "tv_delta")
#: optional keys: the MOBIL timers (default: highway-env's function of the initial position)
OPTIONAL_KEYS = ("fv_timer", "tv_timer")


def sample_scenarios(config: Mapping[str, Any], rng: np.random.Generator, n: int) -> dict:
    """N scenarios drawn from `rng` (vectorised; not the same stream as the highway-env backend)."""
    u = rng.uniform(size=n)
    if config["tv_intention"] is not None:
        yielding = np.full(n, config["tv_intention"] == cfg.YIELDING)
    else:
        yielding = u < config["p_yield"]
    if config["tv_svo_deg"] is not None:
        svo = np.full(n, float(config["tv_svo_deg"]))
    else:
        mean = np.where(yielding, config["svo_yielding_mean"], config["svo_passing_mean"])
        std = np.where(yielding, config["svo_yielding_std"], config["svo_passing_std"])
        svo = np.clip(rng.normal(mean, std), 0.0, 90.0)
    out: dict[str, Any] = {
        "tv_intention": np.where(yielding, cfg.YIELDING, cfg.PASSING).astype(object),
        "tv_svo_deg": svo,
    }
    for key in ("av_speed", "fv_gap", "fv_speed", "tv_gap", "tv_speed", "tv_reaction_time"):
        low, high = cfg.range_of(key, config[key])
        out[key] = np.full(n, low) if low == high else rng.uniform(low, high, size=n)
    out["fv_delta"] = rng.uniform(*DELTA_RANGE, size=n)
    out["tv_delta"] = rng.uniform(*DELTA_RANGE, size=n)
    return out


def check_scenarios(scenarios: Mapping[str, Any], n: int) -> dict:
    """Arrays of shape (n,) for every key; ValueError naming a missing key or a wrong shape."""
    missing = [k for k in SCENARIO_KEYS if k not in scenarios]
    if missing:
        raise ValueError(f"scenario key(s) {missing} missing; required: {list(SCENARIO_KEYS)}")
    unknown = sorted(set(scenarios) - set(SCENARIO_KEYS) - set(OPTIONAL_KEYS))
    if unknown:
        raise ValueError(f"unknown scenario key(s) {unknown}")
    out = {}
    for key, value in scenarios.items():
        arr = np.asarray(value, dtype=object if key == "tv_intention" else float)
        if arr.shape != (n,):
            raise ValueError(f"scenario key {key!r} has shape {arr.shape}; expected ({n},)")
        out[key] = arr
    bad = set(out["tv_intention"]) - set(cfg.INTENTIONS)
    if bad:
        raise ValueError(f"scenario key 'tv_intention' has {sorted(bad)}; allowed {list(cfg.INTENTIONS)}")
    return out
