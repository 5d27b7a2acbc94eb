"""The random draws of N episodes' initial conditions, vectorised (or injected).

The same distributions as `LaneChangeEnv._reset`: intention ~ Bernoulli(p_yield) unless forced,
SVO ~ the class-conditional normal clipped to [0, 90] unless fixed, the range keys uniform, IDM's
exponent delta of the FV and the TV uniform in IDMVehicle.DELTA_RANGE.  The MOBIL timers are
highway-env's deterministic function of the initial position unless given.

A stream (``tv_count`` k > 1): each extra TV j = 1..k-1 has its own intention, SVO, speed,
reaction time and delta, drawn as TV 0's, and its time headway behind TV j-1,
h = max(tv_headway_min, tv_headway_median exp(tv_headway_sigma z)), z standard normal;
`tv_gap[:, j]` is TV j's centre distance behind the AV (TV j-1's plus VEHICLE_LENGTH plus h
times TV j's speed).  The TV keys are then arrays of shape (n, k).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.special import ndtri

from socialdrive.sim import config as cfg
from socialdrive.sim.driver_models import DELTA_RANGE
from socialdrive.sim.noise import env_seeds

#: the keys of a scenario (LaneChangeEnv.scenario's), each an array of shape (N,) (the TV keys
#: (N, k) for a stream of k > 1 TVs)
SCENARIO_KEYS = ("tv_intention", "tv_svo_deg", "tv_reaction_time", "av_speed", "fv_gap",
                 "fv_speed", "tv_gap", "tv_speed", "fv_delta", "tv_delta")
#: optional keys: the MOBIL timers (default: highway-env's function of the initial position)
OPTIONAL_KEYS = ("fv_timer", "tv_timer")
#: the keys with one value per TV: shape (N, k) for k > 1 TVs
TV_KEYS = ("tv_intention", "tv_svo_deg", "tv_reaction_time", "tv_gap", "tv_speed", "tv_delta",
           "tv_timer")


#: uniform draws per scenario of one TV, in this order (columns of `scenarios_from_uniforms`'s input)
UNIFORM_COLUMNS = ("intention", "svo", "av_speed", "fv_gap", "fv_speed", "tv_gap", "tv_speed",
                   "tv_reaction_time", "fv_delta", "tv_delta")
#: the uniforms of each extra TV j >= 1 of a stream, after UNIFORM_COLUMNS, in this order
EXTRA_TV_COLUMNS = ("intention", "svo", "headway", "speed", "reaction", "delta")


def uniform_columns(tv_count: int = 1) -> tuple[str, ...]:
    """The uniform columns of a scenario of `tv_count` TVs: UNIFORM_COLUMNS, then each extra
    TV's EXTRA_TV_COLUMNS suffixed by its index (``intention1``, ..., ``delta1``, ``intention2``, ...)."""
    return UNIFORM_COLUMNS + tuple(f"{name}{j}" for j in range(1, tv_count)
                                   for name in EXTRA_TV_COLUMNS)


def sample_scenarios(config: Mapping[str, Any], rng: np.random.Generator, n: int) -> dict:
    """N scenarios drawn from `rng` (vectorised; not the same stream as the highway-env backend)."""
    return scenarios_from_uniforms(config, rng.random((n, len(uniform_columns(config["tv_count"])))))


def _svo_given(config: Mapping[str, Any], yielding, u_svo) -> np.ndarray:
    """SVO (deg) of TVs of intentions `yielding` (bool) from uniforms of the same shape: the
    class-conditional normal clipped to [0, 90], unless `tv_svo_deg` fixes it."""
    if config["tv_svo_deg"] is not None:
        return np.full(np.shape(u_svo), float(config["tv_svo_deg"]))
    mean = np.where(yielding, config["svo_yielding_mean"], config["svo_passing_mean"])
    std = np.where(yielding, config["svo_yielding_std"], config["svo_passing_std"])
    return np.clip(mean + std * ndtri(u_svo), 0.0, 90.0)


def _intentions_and_svo(config: Mapping[str, Any], u_intention, u_svo):
    """(intention (object), SVO) from two uniform columns of equal shape."""
    if config["tv_intention"] is not None:
        yielding = np.full(u_intention.shape, config["tv_intention"] == cfg.YIELDING)
    else:
        yielding = u_intention < config["p_yield"]
    svo = _svo_given(config, yielding, u_svo)
    return np.where(yielding, cfg.YIELDING, cfg.PASSING).astype(object), svo


#: what a scenario hides from the AV (`hidden_draws`), the arguments of `BatchSimulator.set_hidden`
HIDDEN_KEYS = ("tv_intention", "tv_svo_deg", "tv_reaction_time", "tv_delta", "fv_delta")


def hidden_draws(config: Mapping[str, Any], u: np.ndarray, yielding=None) -> dict:
    """What the AV cannot observe of n scenarios drawn from uniforms `u` (as
    `scenarios_from_uniforms`: the same distributions), arrays (n, k) (`fv_delta` (n,)): each
    TV's intention, SVO, reaction time and IDM exponent, and the FV's exponent.  `yielding`
    ((n, k) bool) imposes the intentions; the SVO is then drawn from each TV's imposed class."""
    k = config["tv_count"]
    sc = scenarios_from_uniforms(config, u)
    n = u.shape[0]
    out = {key: np.asarray(sc[key]).reshape(n, k) for key in HIDDEN_KEYS if key != "fv_delta"}
    out["fv_delta"] = np.asarray(sc["fv_delta"]).reshape(n)
    if yielding is not None:
        yielding = np.asarray(yielding, dtype=bool).reshape(n, k)
        names = uniform_columns(k)
        svo_cols = [names.index("svo")] + [names.index(f"svo{j}") for j in range(1, k)]
        out["tv_intention"] = np.where(yielding, cfg.YIELDING, cfg.PASSING).astype(object)
        out["tv_svo_deg"] = _svo_given(config, yielding, u[:, svo_cols])
    return out


def _uniform(config: Mapping[str, Any], key: str, u) -> np.ndarray:
    low, high = cfg.range_of(key, config[key])
    return np.full(u.shape, float(low)) if low == high else low + (high - low) * u


def scenarios_from_uniforms(config: Mapping[str, Any], u: np.ndarray) -> dict:
    """Scenarios from uniforms in [0, 1), shape (n, len(uniform_columns(tv_count))), by inverse
    transforms (the normals by their inverse CDF), so that any stream of uniforms can drive them."""
    u = np.asarray(u, dtype=float)
    k = config["tv_count"]
    width = len(uniform_columns(k))
    if u.ndim != 2 or u.shape[1] != width:
        raise ValueError(f"uniforms must have shape (n, {width}) for tv_count={k}, got {u.shape}")
    n = u.shape[0]
    col = {name: u[:, j] for j, name in enumerate(UNIFORM_COLUMNS)}
    intention, svo = _intentions_and_svo(config, col["intention"], col["svo"])
    out: dict[str, Any] = {"tv_intention": intention, "tv_svo_deg": svo}
    for key in ("av_speed", "fv_gap", "fv_speed", "tv_gap", "tv_speed", "tv_reaction_time"):
        out[key] = _uniform(config, key, col[key])
    lo, hi = DELTA_RANGE
    out["fv_delta"] = lo + (hi - lo) * col["fv_delta"]
    out["tv_delta"] = lo + (hi - lo) * col["tv_delta"]
    if k == 1:
        return out
    extra = u[:, len(UNIFORM_COLUMNS):].reshape(n, k - 1, len(EXTRA_TV_COLUMNS))
    e = {name: extra[:, :, j] for j, name in enumerate(EXTRA_TV_COLUMNS)}
    more_intention, more_svo = _intentions_and_svo(config, e["intention"], e["svo"])
    speeds = np.concatenate([out["tv_speed"][:, None], _uniform(config, "tv_speed", e["speed"])], axis=1)
    out.update({
        "tv_intention": np.concatenate([intention[:, None], more_intention], axis=1),
        "tv_svo_deg": np.concatenate([svo[:, None], more_svo], axis=1),
        "tv_reaction_time": np.concatenate(
            [out["tv_reaction_time"][:, None], _uniform(config, "tv_reaction_time", e["reaction"])],
            axis=1),
        "tv_gap": cfg.stream_gaps(config, out["tv_gap"], speeds, ndtri(e["headway"])),
        "tv_speed": speeds,
        "tv_delta": np.concatenate([out["tv_delta"][:, None], lo + (hi - lo) * e["delta"]], axis=1),
    })
    return out


class EnvStreams:
    """One random stream per env, as `SyncVectorEnv.reset(seed=s)` seeds env i with s + i: env i
    draws its episodes' uniforms from `default_rng(s + i)` (blocks of `BLOCK` at a time), so
    its k-th episode does not depend on when the other envs reset (nor on the policy)."""

    BLOCK = 32

    def __init__(self, n: int, seed, width: int = len(UNIFORM_COLUMNS)) -> None:
        """`seed`: an int (env i from seed + i), one int per env, or None (`noise.env_seeds`)."""
        self.rngs = [np.random.default_rng(s) for s in env_seeds(seed, n)]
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


def check_scenarios(scenarios: Mapping[str, Any], n: int, tv_count: int = 1) -> dict:
    """Arrays of shape (n,) for every key, (n, tv_count) for the `TV_KEYS` of a stream
    (tv_count > 1); ValueError naming a missing key or a wrong shape."""
    missing = [k for k in SCENARIO_KEYS if k not in scenarios]
    if missing:
        raise ValueError(f"scenario key(s) {missing} missing; required: {list(SCENARIO_KEYS)}")
    unknown = sorted(set(scenarios) - set(SCENARIO_KEYS) - set(OPTIONAL_KEYS))
    if unknown:
        raise ValueError(f"unknown scenario key(s) {unknown}")
    out = {}
    for key, value in scenarios.items():
        arr = np.asarray(value, dtype=object if key == "tv_intention" else float)
        shape = (n, tv_count) if tv_count > 1 and key in TV_KEYS else (n,)
        if arr.shape != shape:
            raise ValueError(f"scenario key {key!r} has shape {arr.shape}; expected {shape} "
                             f"(tv_count={tv_count})")
        out[key] = arr
    bad = set(out["tv_intention"].ravel()) - set(cfg.INTENTIONS)
    if bad:
        raise ValueError(f"scenario key 'tv_intention' has {sorted(bad)}; allowed {list(cfg.INTENTIONS)}")
    return out
