"""The belief filter: each TV's log-odds of yielding, from its observed accelerations.

A pure numpy kernel over N envs x k TVs, written once for both backends (they give the same
`interaction_state()`, arrays (N,) and (N, k); the highway-env env's one episode as N = 1).
Per TV, the log-odds of yielding

    l_0 = log(p_yield / (1 - p_yield))                          (the config key ``p_yield``)
    l_t = clip(l_{t-1} + log p(a_t | yielding) - log p(a_t | passing), -bound, bound)

at every policy step t, where a_t is the TV's observed acceleration (``tv_a``, the last
simulation frame's) and each class's likelihood marginalises what the AV cannot see over
`draws` stratified draws theta_m from the population (`population_draws`: the class's SVO
distribution, the reaction time range, IDM's exponent range), each predicting through the
``svo`` TV driver model's own kernels (`socialdrive.sim.tv_model`: `merge_pressure`,
`is_constrained`, `tv_acceleration`, `passer_idm`) an acceleration mu_c(theta_m):

    p(a | c) = 1/M sum_m N(a; mu_c(theta_m), sigma^2)

What the prediction reads is what the AV observes: the TVs' positions, speeds and lane leaders
(``tv_has_leader``, ``tv_leader_gap``, ``tv_leader_v``; the TV's desired speed is its first
frame's speed ``tv_v0``, which is the simulator's TV target speed), and its own lateral motion,
lane and leader (`constants.BELIEF_STATE_KEYS`), from which the TVs' merge pressure follows.
A TV perceives the AV `reaction_time` late: the filter keeps the AV-side percepts of the last
policy steps and gives draw m the one round((reaction_m + 1 / simulation_frequency) *
policy_frequency) policy steps old (none yet: no merge pressure, as the simulator's TV before
its buffer is full).  The clip (`bound`) keeps a TV whose behaviour changes from being stuck at
certainty.  docs/intention-model.md, "The belief filter", gives the choices and their reasons.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.special import logsumexp, ndtri

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, number
from socialdrive.features.residual import lane_leader
from socialdrive.sim import tv_model
from socialdrive.sim.config import DEFAULTS, make_config, range_of
from socialdrive.sim.constants import LANE_WIDTH, PASSING, VEHICLE_LENGTH, YIELDING
from socialdrive.sim.driver_models import ACC_MAX, DELTA_RANGE, idm_acceleration

#: m/s^2, the standard deviation of the Gaussian acceleration noise around each prediction:
#: what the predictions cannot know (the last frame's state against the policy step's, the
#: percept's policy-step resolution, headings); the AUCs move little between 0.25 and 1.0 on
#: `interactive` and `us101` (docs/intention-model.md, "The belief filter")
BELIEF_SIGMA = 0.5
#: the clip of the log-odds: P(yield) stays within [0.0025, 0.9975], so that a TV that changes
#: its behaviour is re-learnt within a few steps
BELIEF_BOUND = 6.0
#: stratified draws per class of the hidden values (SVO, reaction time, IDM exponent)
BELIEF_DRAWS = 8
#: (need, dx, dv, the AV leads the TV) of one policy step's AV-side percept
_PERCEPT = 4


def sim_config(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """The validated scenario config of `config`: overrides, or an env's whole config (the
    highway-env env's has highway-env's own keys too, which are left out)."""
    return make_config({k: v for k, v in (config or {}).items() if k in DEFAULTS})


@dataclass(frozen=True)
class BeliefSettings:
    """The filter's parameters (the module docstring's sigma, bound and M)."""

    sigma: float = BELIEF_SIGMA
    bound: float = BELIEF_BOUND
    draws: int = BELIEF_DRAWS

    def __post_init__(self) -> None:
        check_bounds({"sigma": self.sigma, "bound": self.bound, "draws": self.draws},
                     {"sigma": number(0, 100, lo_incl=False), "bound": number(0, 100, lo_incl=False),
                      "draws": POSITIVE_INTEGER}, what="belief filter:")


@dataclass(frozen=True)
class Population:
    """The hidden values' draws: per class the SVO (M,), and the reaction times and IDM
    exponents (M,) shared by both classes (common draws: the classes differ in the SVO and the
    passer options only, not in draw noise)."""

    svo: dict[str, np.ndarray]
    reaction: np.ndarray
    delta: np.ndarray


def population_draws(config: Mapping[str, Any], draws: int = BELIEF_DRAWS) -> Population:
    """M = `draws` stratified draws (Latin hypercube, a fixed permutation: the same on every run
    and backend) of what the AV cannot see, as `batch.scenario` samples it: the SVO from each
    class's normal clipped to [0, 90] (or the fixed ``tv_svo_deg``), the reaction time uniform
    in ``tv_reaction_time``, the exponent uniform in DELTA_RANGE."""
    c = sim_config(config)
    u = (np.arange(draws) + 0.5) / draws
    perm = np.random.default_rng(0).permuted(np.tile(np.arange(draws), (3, 1)), axis=1)
    u_svo, u_r, u_d = u[perm[0]], u[perm[1]], u[perm[2]]
    svo = {}
    for cls, key in ((YIELDING, "yielding"), (PASSING, "passing")):
        if c["tv_svo_deg"] is not None:
            svo[cls] = np.full(draws, float(c["tv_svo_deg"]))
        else:
            svo[cls] = np.clip(c[f"svo_{key}_mean"] + c[f"svo_{key}_std"] * ndtri(u_svo), 0, 90)
    low, high = range_of("tv_reaction_time", c["tv_reaction_time"])
    lo, hi = DELTA_RANGE
    return Population(svo, low + (high - low) * u_r, lo + (hi - lo) * u_d)


def av_lane_leader(av_x, av_lane, others_x, others_v, others_lane,
                   lane_end: tuple[float, int] | None):
    """(has (N,) bool, gap (N,) m, speed (N,) m/s) of the AV's own-lane leader among the other
    vehicles (N, M) and the lane end's obstacle (x, lane; speed 0), `features.residual.lane_leader`;
    without one the gap is inf and the speed 0 (not NaN: an info's values compare equal to
    themselves, which Gymnasium's determinism check asks)."""
    others_x, others_v, others_lane = (np.asarray(a, dtype=np.float64)
                                       for a in (others_x, others_v, others_lane))
    if lane_end is not None:
        n = others_x.shape[0]
        others_x = np.column_stack([others_x, np.full(n, float(lane_end[0]))])
        others_v = np.column_stack([others_v, np.zeros(n)])
        others_lane = np.column_stack([others_lane, np.full(n, float(lane_end[1]))])
    has, gap, speed = lane_leader(np.asarray(av_x, dtype=np.float64),
                                  np.asarray(av_lane, dtype=np.float64), others_x, others_v,
                                  others_lane)
    return has, np.where(has, gap, np.inf), np.where(has, speed, 0.0)


def state_arrays(state: Mapping[str, Any], n: int, k: int) -> dict[str, np.ndarray]:
    """An interaction state's entries as float64 arrays: av_* (n, 1), tv_* (n, k) (a highway-env
    env's floats and (k,) arrays, or a vector env's (n,) and (n, k))."""
    out = {}
    for key, value in state.items():
        shape = (n, k) if key.startswith("tv_") else (n, 1)
        out[key] = np.asarray(value, dtype=np.float64).reshape(shape)
    return out


def percept_now(st: Mapping[str, np.ndarray], p: tv_model.TVParams) -> np.ndarray:
    """(n, k, 4): each TV's percept of the AV now as the simulator's TV forms it
    (`batch.drivers.perceived_now`): the merge pressure, dx = x_AV - x_TV, dv = v_AV - v_TV,
    and 1.0 where the AV is the TV's own-lane leader (the TV's leader is at the AV's distance
    in the AV's lane)."""
    toward = np.sign(st["tv_lane"] - st["av_lane"])
    lateral = st["av_y"] - LANE_WIDTH * st["av_lane"]
    has = st["av_has_leader"] > 0.5
    gap = np.where(has, st["av_leader_gap"], np.inf)
    leader_v = np.where(has, st["av_leader_v"], 0.0)
    constrained = tv_model.is_constrained(gap, st["av_v"], leader_v, has, p)
    same_lane = st["tv_lane"] == st["av_lane"]
    need = tv_model.merge_pressure(lateral * toward, st["av_vy"] * toward, constrained, same_lane, p)
    dx = st["av_x"] - st["tv_x"]
    dv = st["av_v"] - st["tv_v"]
    leads = ((st["tv_has_leader"] > 0.5) & same_lane
             & (np.abs(np.nan_to_num(st["tv_leader_gap"], nan=np.inf) - dx) < 1e-6))
    return np.stack(np.broadcast_arrays(need, dx, dv, leads.astype(np.float64)), axis=-1)


@dataclass(frozen=True)
class BeliefState:
    """The filter's memory of N envs: log-odds (N, k), the AV-side percepts of the last H
    policy steps (N, H, k, 4) as a ring, and how many the episode has pushed (N,)."""

    log_odds: np.ndarray
    history: np.ndarray
    count: np.ndarray

    @property
    def p_yield(self) -> np.ndarray:
        """(N, k) P(yield) = the logistic of the log-odds."""
        return 1.0 / (1.0 + np.exp(-self.log_odds))


class BeliefFilter:
    """The module's filter for N envs of one config: `update` at every policy step.

    `update(state, fresh)`: the envs in `fresh` have just reset (their belief back to the prior,
    their history cleared, the first percept stored, no evidence yet); the others add the
    evidence of their TVs' last accelerations.  `peek` is `update` without keeping the result
    (the last observation of an episode an autoreset has already replaced)."""

    def __init__(self, config: Mapping[str, Any] | None, num_envs: int, tv_count: int | None = None,
                 settings: BeliefSettings = BeliefSettings()) -> None:
        self.config = sim_config(config)
        self.settings = settings
        self.n = int(num_envs)
        self.k = int(self.config["tv_count"] if tv_count is None else tv_count)
        self.population = population_draws(self.config, settings.draws)
        step = 1.0 / float(self.config["policy_frequency"])
        frame = 1.0 / float(self.config["simulation_frequency"])
        #: (M,) policy steps between the percept a draw's TV acts on and the newest one
        self.lags = np.rint((self.population.reaction + frame) / step).astype(np.int64)
        self.size = int(self.lags.max()) + 1
        p = float(self.config["p_yield"])
        with np.errstate(divide="ignore"):
            prior = np.log(p) - np.log1p(-p)
        self.prior = float(np.clip(prior, -settings.bound, settings.bound))
        self.params = {c: [tv_model.TVParams.from_config(self.config, c, float(svo), float(r))
                           for svo, r in zip(self.population.svo[c], self.population.reaction,
                                             strict=True)]
                       for c in (YIELDING, PASSING)}
        self.state = self._empty()

    def _empty(self) -> BeliefState:
        return BeliefState(np.full((self.n, self.k), self.prior),
                           np.zeros((self.n, self.size, self.k, _PERCEPT)),
                           np.zeros(self.n, dtype=np.int64))

    def reset(self) -> None:
        """Every env back to the prior, its history forgotten."""
        self.state = self._empty()

    def update(self, state: Mapping[str, Any], fresh: np.ndarray | bool | None = None
               ) -> np.ndarray:
        """(N, k) P(yield) after this policy step's `state` (`interaction_state()`), kept."""
        self.state = self.advance(self.state, state, fresh)
        return self.state.p_yield

    def peek(self, state: Mapping[str, Any], fresh: np.ndarray | bool | None = None
             ) -> np.ndarray:
        """(N, k) P(yield) `update` would give, the filter unchanged."""
        return self.advance(self.state, state, fresh).p_yield

    def advance(self, belief: BeliefState, state: Mapping[str, Any],
                fresh: np.ndarray | bool | None = None) -> BeliefState:
        """The new `BeliefState` (pure: `belief` is not modified)."""
        fresh = np.broadcast_to(np.asarray(False if fresh is None else fresh, dtype=bool), (self.n,))
        st = state_arrays(state, self.n, self.k)
        percept = percept_now(st, self.params[YIELDING][0])
        count = np.where(fresh, 0, belief.count)
        history = np.where(fresh[:, None, None, None], 0.0, belief.history)
        history[np.arange(self.n), count % self.size] = percept
        count = count + 1
        llr = self.log_likelihood_ratio(st, history, count)
        log_odds = np.where(fresh[:, None], self.prior,
                            np.clip(belief.log_odds + llr, -self.settings.bound,
                                    self.settings.bound))
        return replace(belief, log_odds=log_odds, history=history, count=count)

    def lagged(self, history: np.ndarray, count: np.ndarray, lag: int, now: np.ndarray
               ) -> np.ndarray:
        """(N, k, 4) the percept `lag` policy steps before the newest; where the episode has
        none that old: no merge pressure, the current dx and dv, the AV not the leader."""
        at = count - 1 - lag
        old = history[np.arange(self.n), np.maximum(at, 0) % self.size]
        none = np.concatenate([np.zeros_like(now[..., :1]), now[..., 1:3],
                               np.zeros_like(now[..., :1])], axis=-1)
        return np.where((at >= 0)[:, None, None], old, none)

    def predictions(self, st: Mapping[str, np.ndarray], history: np.ndarray, count: np.ndarray
                    ) -> dict[str, np.ndarray]:
        """class -> (M, N, k) the accelerations the svo model predicts of each TV under draw m."""
        now = history[np.arange(self.n), (count - 1) % self.size]
        has = st["tv_has_leader"] > 0.5
        gap = np.where(has, st["tv_leader_gap"], 1.0)
        front_v = np.where(has, st["tv_leader_v"], 0.0)
        out: dict[str, list[np.ndarray]] = {YIELDING: [], PASSING: []}
        for m, lag in enumerate(self.lags):
            need, dx, dv, was = np.moveaxis(self.lagged(history, count, int(lag), now), -1, 0)
            delta = float(self.population.delta[m])
            a_idm = idm_acceleration(st["tv_v"], st["tv_v0"], delta, has_front=has, gap=gap,
                                     front_speed=front_v)
            a_free = idm_acceleration(st["tv_v"], st["tv_v0"], delta)
            for c in (YIELDING, PASSING):
                p = self.params[c][m]
                a = tv_model.passer_idm(a_idm, a_free, now[..., 3] > 0.5, was > 0.5, c,
                                        p.passer_delayed_leader)
                a = tv_model.tv_acceleration(p, a, need, dx, dv, VEHICLE_LENGTH)
                out[c].append(np.clip(a, -ACC_MAX, ACC_MAX))
        return {c: np.stack(v) for c, v in out.items()}

    def log_likelihood_ratio(self, st: Mapping[str, np.ndarray], history: np.ndarray,
                             count: np.ndarray) -> np.ndarray:
        """(N, k) log p(tv_a | yielding) - log p(tv_a | passing), each the mixture over the
        draws of Gaussians of standard deviation sigma around the predictions."""
        mu = self.predictions(st, history, count)
        a = st["tv_a"][None]
        s2 = 2.0 * self.settings.sigma ** 2
        ll = {c: logsumexp(-(a - mu[c]) ** 2 / s2, axis=0) for c in mu}
        return ll[YIELDING] - ll[PASSING]
