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
from scipy.special import ndtri

from socialdrive.sim import config as cfg
from socialdrive.sim.driver_models import DELTA_RANGE

#: the keys of a scenario (LaneChangeEnv.scenario's), each an array of shape (N,)
SCENARIO_KEYS = ("tv_intention", "tv_svo_deg", "tv_reaction_time", "av_speed", "fv_gap",
                 "fv_speed", "tv_gap", "tv_speed", "fv_delta", "tv_delta")
#: optional keys: the MOBIL timers (default: highway-env's function of the initial position)
OPTIONAL_KEYS = ("fv_timer", "tv_timer")


#: uniform draws per scenario, in this order (columns of `scenarios_from_uniforms`'s input)
UNIFORM_COLUMNS = ("intention", "svo", "av_speed", "fv_gap", "fv_speed", "tv_gap", "tv_speed",
                   "tv_reaction_time", "fv_delta", "tv_delta")


def sample_scenarios(config: Mapping[str, Any], rng: np.random.Generator, n: int) -> dict:
    """N scenarios drawn from `rng` (vectorised; not the same stream as the highway-env backend)."""
    return scenarios_from_uniforms(config, rng.random((n, len(UNIFORM_COLUMNS))))


def scenarios_from_uniforms(config: Mapping[str, Any], u: np.ndarray) -> dict:
    """Scenarios from uniforms in [0, 1), shape (n, len(UNIFORM_COLUMNS)), by inverse transforms
    (the SVO's normal by its inverse CDF), so that any stream of uniforms can drive them."""
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != len(UNIFORM_COLUMNS):
        raise ValueError(f"uniforms must have shape (n, {len(UNIFORM_COLUMNS)}), got {u.shape}")
    n = u.shape[0]
    col = {name: u[:, j] for j, name in enumerate(UNIFORM_COLUMNS)}
    if config["tv_intention"] is not None:
        yielding = np.full(n, config["tv_intention"] == cfg.YIELDING)
    else:
        yielding = col["intention"] < config["p_yield"]
    if config["tv_svo_deg"] is not None:
        svo = np.full(n, float(config["tv_svo_deg"]))
    else:
        mean = np.where(yielding, config["svo_yielding_mean"], config["svo_passing_mean"])
        std = np.where(yielding, config["svo_yielding_std"], config["svo_passing_std"])
        svo = np.clip(mean + std * ndtri(col["svo"]), 0.0, 90.0)
    out: dict[str, Any] = {
        "tv_intention": np.where(yielding, cfg.YIELDING, cfg.PASSING).astype(object),
        "tv_svo_deg": svo,
    }
    for key in ("av_speed", "fv_gap", "fv_speed", "tv_gap", "tv_speed", "tv_reaction_time"):
        low, high = cfg.range_of(key, config[key])
        out[key] = np.full(n, float(low)) if low == high else low + (high - low) * col[key]
    lo, hi = DELTA_RANGE
    out["fv_delta"] = lo + (hi - lo) * col["fv_delta"]
    out["tv_delta"] = lo + (hi - lo) * col["tv_delta"]
    return out


class EnvStreams:
    """One random stream per env, as `SyncVectorEnv.reset(seed=s)` seeds env i with s + i: env i
    draws its episodes' uniforms from `default_rng(s + i)` (blocks of `BLOCK` at a time), so
    its k-th episode does not depend on when the other envs reset (nor on the policy)."""

    BLOCK = 32

    def __init__(self, n: int, seed: int | None) -> None:
        width = len(UNIFORM_COLUMNS)
        self.rngs = [np.random.default_rng(None if seed is None else seed + i) for i in range(n)]
        self.buf = np.stack([g.random((self.BLOCK, width)) for g in self.rngs])
        self.pos = np.zeros(n, dtype=np.int64)

    def draw(self, rows: np.ndarray) -> np.ndarray:
        """The next uniforms of each env in `rows` (distinct), shape (len(rows), width)."""
        rows = np.asarray(rows, dtype=np.int64)
        for r in rows[self.pos[rows] >= self.BLOCK]:
            self.buf[r] = self.rngs[r].random(self.buf.shape[1:])
            self.pos[r] = 0
        out = self.buf[rows, self.pos[rows]]
        self.pos[rows] += 1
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
