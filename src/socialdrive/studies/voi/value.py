"""The value of information: the scripted reference policies on the same episodes.

The policies play the same episodes (the same scenario draws: on the batch backend the
scenarios of `sample_scenarios(config, default_rng(seed), episodes)`, on highway-env the seeds
seed .. seed + episodes - 1), so every comparison is paired episode by episode:

* `cautious`, `trusting`, `wary` and `oracle` from `socialdrive.sim.policies` (the gap rules
  with the post-merge brake);
* the look-ahead planners `planner-blind`, `planner-informed`, `planner-exact`
  (`socialdrive.sim.batch.planner`, batch only: `planners=False` leaves them out);
* `estimate`, the scripted counterpart of DQN-YI: at every step P(yield) of the TV from the
  intention model (the features of `interaction_state()`, as `IntentionObservation` computes
  them), then the gap rule trusting the TV when P(yield) >= `threshold`, wary otherwise (the
  oracle's rule with the estimated intention); in a stream, P(yield) of each TV (pair by pair)
  and the trust TV by TV;
* `estimate-belief`, the same gap rule on the belief filter's P(yield) of each TV
  (`socialdrive.sim.belief`: the log-odds of yielding from each TV's observed accelerations
  under the svo driver model's yielding and passing predictions) instead of the network's.

`voi_success` = success(oracle) - the best blind success (the best of `BLIND`: cautious,
trusting, wary and planner-blind), in points; `voi_time` and `voi_courtesy` the oracle's mean
time to the lane change and courtesy measure minus the best blind policy's; `recovered` = (success(estimate) - best blind) / (success(oracle) - best
blind), and `recovered_belief` the same of `estimate-belief`.  Both with a paired percentile bootstrap over episodes: each resample draws episodes
(the same draw for every policy) and takes the best blind policy of that resample, so the
choice of the better blind policy is inside the interval.

Memory does not grow with the episodes beyond a few bytes each: each policy's episodes are kept
as `EpisodeArrays` (the numbers the summaries read, 18 bytes an episode), the batch backend runs
them in chunks (`iter_batch_episodes`) and the bootstraps draw their resamples a block at a time
(`intervals.resample_blocks`); the numbers are those of one lockstep run and one draw.  Episodes
are bounded by `MAX_EPISODES`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from socialdrive.agents.estimators import BeliefEstimator, NetworkEstimator, checked
from socialdrive.agents.observations import interaction_arrays
from socialdrive.bounds import check_bounds, integer, number
from socialdrive.intent.model import IntentModel
from socialdrive.intervals import bootstrap_mean, resample_blocks
from socialdrive.progress import Progress
from socialdrive.sim.config import YIELDING, make_config
from socialdrive.sim.constants import TV
from socialdrive.sim.episode_stats import OUTCOMES, EpisodeOutcome, outcome_rates
from socialdrive.sim.policies import gap_rule_actions
from socialdrive.studies.voi.names import BLIND, ESTIMATES, PLANNERS, REFERENCES, VOI_POLICIES

__all__ = ["BLIND", "ESTIMATES", "PLANNERS", "REFERENCES", "VOI_POLICIES"]  # re-exported

#: the endpoints of the VOI: success (points), time to merge (s), courtesy (m/s^2)
ENDPOINTS = ("success", "time", "courtesy")
BACKENDS = ("batch", "highway")
N_BOOT = 2000
#: most episodes of a VOI (`socialdrive voi`, and each cell of `voi-map`), which a 2-core
#: machine runs: measured on one core (interactive preset, batch), about 550 episodes of the
#: five policies a second (1e7: 5 h) and the summaries' bootstraps 35 min more at 1e7 (with the
#: look-ahead planners 17-26 episodes of the eight a second, measured on the interactive and
#: dense presets: 1e7 would take about a week); memory about 0.5 GB plus 22 bytes an episode and
#: policy (1e7: 0.7 GB; the bootstraps' peak at 1e7
#: stays under 1 GB, within a 5 GB limit of address space)
MAX_EPISODES = 10_000_000
EPISODES = integer(1, MAX_EPISODES)


class EstimatorPolicy:
    """`estimate`'s gap rule on an intention estimator's P(yield) (`agents.estimators`):
    trusting toward each TV whose P(yield) >= `threshold`, wary toward the others (the oracle's
    rule with the estimated intention), TV by TV in a stream.  Called once per policy step with
    the state (`policy_state`), `interaction_state()` and `fresh` (N,) bool (the envs whose
    episode has just begun) of N envs of the scenario `config`; `reset()` before new envs.
    `estimate` is this rule on the paper's network (`NetworkEstimator`), `estimate-belief` on
    the belief filter (`BeliefEstimator`), `estimate[name]` on an estimator of your own."""

    def __init__(self, estimator: Any, threshold: float, config: Mapping[str, Any],
                 name: str = "estimate") -> None:
        self.estimator, self.threshold, self.config, self.name = estimator, threshold, config, name
        self.shape: tuple[int, int] | None = None

    def reset(self) -> None:
        self.shape = None  # the estimator is reset at the next call

    def __call__(self, state, interaction: Mapping, fresh) -> np.ndarray:
        shape = (state.n, state.x.shape[1] - TV)  # the TVs of the state arrays: AV, FV, TV 0..
        if shape != self.shape:
            self.estimator.reset(*shape, self.config)
            self.shape = shape
        arrays = interaction_arrays(interaction, *shape, self.name, tuple(self.estimator.keys))
        p = checked(self.estimator.estimate(arrays, np.asarray(fresh, dtype=bool).reshape(-1)),
                    shape, self.estimator)
        return gap_rule_actions(state, p >= self.threshold, wary=True)


def estimator_policy(name: str, s: VoiSettings, model: IntentModel, config: Mapping[str, Any]
                     ) -> EstimatorPolicy:
    """The estimate policy `name` of the VOI's set: `estimate` (`model`'s network),
    `estimate-belief` (the belief filter) or `estimate[own]` (`s.estimators`)."""
    estimator = (NetworkEstimator(model) if name == "estimate" else
                 BeliefEstimator() if name == "estimate-belief" else _own_estimator(name, s))
    return EstimatorPolicy(estimator, s.threshold, config, name)


def _own_estimator(name: str, s: VoiSettings) -> Any:
    """The estimator of your own the row `estimate[spec]` plays (`s.estimators`), else None."""
    inner = name.removeprefix("estimate[").removesuffix("]")
    return dict(s.estimators).get(inner) if name == f"estimate[{inner}]" else None


def is_estimate(name: str, s: VoiSettings) -> bool:
    return name in ("estimate", "estimate-belief") or _own_estimator(name, s) is not None


@dataclass(frozen=True)
class VoiSettings:
    episodes: int
    backend: str = "batch"
    config: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0
    threshold: float = 0.5
    model: IntentModel | None = None  # None: the packaged "sim" model
    planners: bool = True  # also the look-ahead planners (batch only)
    planner_copies: int = 16  # scenario copies per env and decision (blind, informed)
    planner_horizon: float = 6.0  # s, the planners' look-ahead
    #: policies of your own played beside the references: (name, policy) pairs, each policy
    #: anything `runs.external.as_policy` takes, seeing the env's Kinematics observation
    #: (batch backend only); rows of the report, not part of the VOI
    extra: tuple[tuple[str, Any], ...] = ()
    #: intention estimators of your own (`agents.estimators`): (name, estimator) pairs, each
    #: played as `estimate`'s gap rule on its P(yield) (rows `estimate[name]`), on either backend
    estimators: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        check_bounds({"episodes": self.episodes, "seed": self.seed, "threshold": self.threshold},
                     {"episodes": EPISODES, "seed": integer(0), "threshold": number(0, 1)},
                     what="voi:")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend {self.backend!r}; allowed: {', '.join(BACKENDS)}")
        if self.planners and self.backend != "batch":
            raise ValueError(f"the look-ahead planners ({', '.join(PLANNERS)}) run on the batch "
                             f"backend only; pass --no-planners with --backend {self.backend}")
        if self.planners:
            self.planner_settings()  # validate
        if self.extra and self.backend != "batch":
            raise ValueError("policies of your own (--policy) play on the batch backend only")
        names = [n for n, _ in self.extra] + [f"estimate[{n}]" for n, _ in self.estimators]
        if len(set(names)) != len(names) or set(names) & set(VOI_POLICIES):
            raise ValueError(f"--policy: each policy once, and not named as a reference "
                             f"policy ({names})")
        make_config(dict(self.config))  # validate before any work

    @property
    def policies(self) -> tuple[str, ...]:
        """The policies this VOI plays, in `VOI_POLICIES`' order, then the `extra` ones."""
        return (*(p for p in VOI_POLICIES if self.planners or p not in PLANNERS),
                *(n for n, _ in self.extra), *(f"estimate[{n}]" for n, _ in self.estimators))

    def planner_settings(self):
        from socialdrive.sim.batch.planner import PlannerSettings

        return PlannerSettings(self.planner_copies, self.planner_horizon)


_CODES = {k: i for i, k in enumerate(OUTCOMES)}


class EpisodeArrays:
    """One policy's episodes as the VOI's summaries read them, in episode order: compact arrays
    of 22 bytes an episode (a list of `EpisodeOutcome` takes about a kilobyte an episode).

    `outcome` (int8): the index in OUTCOMES of the episode's outcome; `lane_change_step`
    (int32): `EpisodeOutcome.lane_change_step`, 0 without a lane change; `episode_return`
    (float64); `tv_yields` (bool): `tv_intention` is yielding (the scenario's, the same for
    every policy: the pairing); `courtesy` (float32): the courtesy measure, the speed the TVs
    lost to braking since the AV's lane-change decision, summed over the TVs (m/s,
    `BatchSimulator.tv_brake_loss`); `brake_max` (float32): the strongest braking of any TV
    since then (m/s^2, `BatchSimulator.tv_brake_max`); both nan where the backend does not give
    them (highway-env)."""

    __slots__ = ("outcome", "lane_change_step", "episode_return", "tv_yields", "courtesy",
                 "brake_max")
    __hash__ = None  # type: ignore[assignment]  (mutable arrays)

    def __init__(self, n: int) -> None:
        self.outcome = np.zeros(n, dtype=np.int8)
        self.lane_change_step = np.zeros(n, dtype=np.int32)
        self.episode_return = np.zeros(n, dtype=np.float64)
        self.tv_yields = np.zeros(n, dtype=bool)
        self.courtesy = np.full(n, np.nan, dtype=np.float32)
        self.brake_max = np.full(n, np.nan, dtype=np.float32)

    @classmethod
    def of(cls, outcomes: Sequence[EpisodeOutcome]) -> EpisodeArrays:
        arrays = cls(len(outcomes))
        arrays.put(0, outcomes)
        return arrays

    def put(self, start: int, outcomes: Sequence[EpisodeOutcome]) -> int:
        """Episodes start, start + 1, ...: these outcomes; the next episode's index."""
        n = len(outcomes)
        at = slice(start, start + n)
        self.outcome[at] = np.fromiter((_CODES[o.outcome] for o in outcomes), np.int8, n)
        self.lane_change_step[at] = np.fromiter((o.lane_change_step or 0 for o in outcomes),
                                                np.int32, n)
        self.episode_return[at] = np.fromiter((o.episode_return for o in outcomes), np.float64, n)
        self.tv_yields[at] = np.fromiter((o.tv_intention == YIELDING for o in outcomes), bool, n)
        for name, key in (("courtesy", "tv_brake_loss"), ("brake_max", "tv_brake_max")):
            values = getattr(outcomes, key, None)  # the batch runner's `EpisodeList`
            getattr(self, name)[at] = np.nan if values is None else values
        return start + n

    def __len__(self) -> int:
        return len(self.outcome)

    @property
    def success(self) -> np.ndarray:
        """(n,) bool: the episode succeeded (no collision)."""
        return self.outcome == _CODES["success"]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EpisodeArrays):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k), equal_nan=k in ("courtesy", "brake_max"))
               for k in self.__slots__)


Outcomes = EpisodeArrays | Sequence[EpisodeOutcome]


def as_arrays(outcomes: Outcomes) -> EpisodeArrays:
    return outcomes if isinstance(outcomes, EpisodeArrays) else EpisodeArrays.of(list(outcomes))


def _batch_outcomes(name: str, s: VoiSettings, model: IntentModel,
                    progress: Progress) -> EpisodeArrays:
    from socialdrive.sim.batch.episodes import iter_batch_episodes

    policy = batch_policy(name, s, model)
    out, at = EpisodeArrays(s.episodes), 0
    for part in iter_batch_episodes(policy, s.episodes, config=s.config, seed=s.seed):
        at = out.put(at, part)
        progress.update(len(part), policy=name)
    return out


def batch_policy(name: str, s: VoiSettings, model: IntentModel,
                 every_episode: bool = False) -> Any:
    """The policy `name` of the VOI's set (`s.policies`) on the batch backend: a gap rule's
    name (`iter_batch_episodes` makes its kernel) or a callable of the batch vector env
    (`estimate`, `estimate-belief`, a policy of your own, the planners, their copies drawn
    from the stream [s.seed, 2, planner]). `every_episode`: the planners plan every episode of
    an env (the VOI's runners count each env's first only, and the planners skip the rest)."""
    from socialdrive.sim.batch.policies import policy_state

    policy: Any = name
    if is_estimate(name, s):
        rule: EstimatorPolicy | None = None
        seen: list[int] = []  # the estimator starts again with each chunk's vector env

        def policy(venv):
            nonlocal rule
            if rule is None:
                rule = estimator_policy(name, s, model, venv.config)
            if seen != [id(venv)]:
                seen[:] = [id(venv)]
                rule.reset()
            return rule(policy_state(venv.sim), venv.interaction_state(),
                        venv.sim.state.steps == 0)  # 0 frames: a new episode
    elif name in dict(s.extra):
        from socialdrive.runs.external import as_policy

        own = as_policy(dict(s.extra)[name])

        def policy(venv):
            return own.act(venv.last_obs, deterministic=True)
    elif name in PLANNERS:
        from socialdrive.sim.batch.planner import LookAheadPlanner

        # the blind and informed copies' draws from their own stream [seed, 2, planner]
        policy = LookAheadPlanner(name, s.planner_settings(),
                                  seed=np.random.SeedSequence([s.seed, 2, PLANNERS.index(name)]),
                                  first_episode_only=not every_episode)
    return policy


def _highway_outcomes(name: str, s: VoiSettings, model: IntentModel,
                      progress: Progress) -> EpisodeArrays:
    import gymnasium as gym

    import socialdrive  # noqa: F401  (registers the env)
    from socialdrive.sim.constants import ENV_ID
    from socialdrive.sim.episodes import run_episode
    from socialdrive.sim.highway.arrays import policy_state
    from socialdrive.sim.highway.policies import make_policy

    if is_estimate(name, s):
        rule = estimator_policy(name, s, model, s.config)

        def policy(base, obs=None) -> int:  # one frame in the trace: a new episode
            return int(rule(policy_state(base), base.interaction_state(),
                            np.array([len(base.trace) == 1]))[0])
    else:
        policy = make_policy(name)
    env = gym.make(ENV_ID, config=dict(s.config))
    out = EpisodeArrays(s.episodes)
    for i in range(s.episodes):
        out.put(i, [run_episode(env, policy, seed=s.seed + i)])
        progress.update(1, policy=name)
    env.close()
    return out


def run_voi(s: VoiSettings, progress: bool = True) -> dict[str, EpisodeArrays]:
    """Each policy's outcomes on the same `s.episodes` episodes, in episode order (`progress`
    False: no bar, as inside the VOI map's own)."""
    model = s.model
    if model is None:
        from socialdrive.intent import load_default_model

        model = load_default_model("sim")
    bar = Progress(s.episodes * len(s.policies), f"voi {s.backend}", enabled=progress)
    results = {}
    try:
        for name in s.policies:
            run = _batch_outcomes if s.backend == "batch" else _highway_outcomes
            results[name] = run(name, s, model, bar)
    finally:
        bar.close()
    return results


@dataclass(frozen=True)
class PolicySummary:
    n: int
    counts: dict[str, int]  # collision, success, neither
    rates: dict[str, tuple[float, float, float]]  # rate, Wilson 95 % (fractions)
    lane_change_time: tuple[float, float, float]  # s: mean, bootstrap 95 % (episodes with one)
    lane_changes: int
    episode_return: tuple[float, float, float]
    #: m/s: the speed the TVs lost to braking after the AV's lane-change decision, mean over
    #: the episodes with a lane change, bootstrap 95 % (nan on highway-env)
    courtesy: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    #: m/s^2: the TVs' strongest braking after the decision, the same mean
    brake_max: tuple[float, float, float] = (math.nan, math.nan, math.nan)


def summarise_policy(outcomes: Outcomes, policy_frequency: float) -> PolicySummary:
    e = as_arrays(outcomes)
    n = len(e)
    counts = {k: int(np.count_nonzero(e.outcome == _CODES[k])) for k in OUTCOMES}
    rates = outcome_rates(counts, n)
    steps = e.lane_change_step
    times = steps[steps > 0] / policy_frequency
    returns = e.episode_return
    mean = lambda x: float(np.mean(x)) if len(x) else math.nan  # noqa: E731

    def changed(values):  # over the episodes with a lane change; none where the backend has none
        x = values[steps > 0].astype(np.float64)
        x = x if np.isfinite(x).all() else np.zeros(0)
        return (mean(x), *bootstrap_mean(x))

    return PolicySummary(n, counts, rates, (mean(times), *bootstrap_mean(times)), len(times),
                         (mean(returns), *bootstrap_mean(returns)), changed(e.courtesy),
                         changed(e.brake_max))


@dataclass(frozen=True)
class Voi:
    best_blind: str
    voi_success: tuple[float, float, float]  # points: estimate, 95 % paired bootstrap
    recovered: tuple[float, float, float]  # fraction: estimate, 95 % over resamples with voi > 0
    recovered_defined: int  # resamples whose denominator was > 0 (of N_BOOT)
    #: s: mean time to the lane change of oracle - of the best blind policy (each over its
    #: episodes with a lane change), 95 % paired bootstrap; < 0: the oracle merges sooner
    voi_time: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    #: m/s: mean courtesy measure (the speed the TVs lost to braking after the lane-change
    #: decision) of oracle - of the best blind policy, over the episodes with a lane change;
    #: < 0: the oracle makes the TVs brake less
    voi_courtesy: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    #: points: success(planner-informed) - success(planner-blind), 95 % paired bootstrap: the
    #: value of the intention to the look-ahead planner (nan without the planners)
    voi_planner: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    #: fraction: `recovered` of `estimate-belief` (the belief filter), the same resamples
    #: (nan where estimate-belief did not play)
    recovered_belief: tuple[float, float, float] = (math.nan, math.nan, math.nan)


def _blind_order(present) -> list[str]:
    """The blind policies played, the preferred first on ties: trusting, then BLIND's order."""
    blind = [k for k in BLIND if k in present]
    return sorted(blind, key=lambda k: k != "trusting")


def paired_voi(results: Mapping[str, Outcomes], n_boot: int = N_BOOT, seed: int = 0,
               policy_frequency: float = 2.0) -> Voi:
    """voi_success, recovered, voi_time and voi_courtesy with the paired bootstrap over
    episodes (module docstring): each resample's best blind policy is the one of highest
    success in that resample (ties: `_blind_order`), and the time and courtesy differences are
    the oracle's minus that policy's."""
    arrays = {k: as_arrays(v) for k, v in results.items()}
    success = {k: a.success.view(np.uint8) for k, a in arrays.items()}
    n = len(success["oracle"])
    if any(len(v) != n for v in success.values()):
        raise ValueError("paired_voi: the policies played different numbers of episodes")
    blind = _blind_order(success)
    # per policy: 0/1 successes, and over the episodes with a lane change the time (steps) and
    # the courtesy measure (0 elsewhere) with the 0/1 indicator
    changed = {k: (a.lane_change_step > 0) for k, a in arrays.items()}
    steps = {k: a.lane_change_step.astype(np.float64) for k, a in arrays.items()}
    brakes = {k: np.where(changed[k], a.courtesy.astype(np.float64), 0.0)
              for k, a in arrays.items()}
    planners = "planner-informed" in success and "planner-blind" in success
    belief = "estimate-belief" in success
    used = [*blind, "oracle", "estimate", *(["planner-informed"] if planners else []),
            *(["estimate-belief"] if belief else [])]

    def stats(sums: Mapping[str, Mapping[str, np.ndarray]]):
        """From per-policy sums over (resampled) episodes: gain, ratio, time and courtesy."""
        rates = np.stack([sums[k]["success"] for k in blind]) / n
        pick = np.argmax(rates, axis=0)  # the first maximum: ties to `_blind_order`
        best_rate = np.take_along_axis(rates, pick[None], 0)[0]
        gain = sums["oracle"]["success"] / n - best_rate
        def share(name: str) -> np.ndarray:  # of the VOI an estimate recovers; nan if it has none
            if name not in sums:
                return np.full(pick.shape, np.nan)
            return np.where(gain > 0, (sums[name]["success"] / n - best_rate) / gain, np.nan)

        with np.errstate(divide="ignore", invalid="ignore"):
            ratio, ratio_b = share("estimate"), share("estimate-belief")
            diffs = []
            for key in ("steps", "brake"):
                of = lambda k: sums[k][key] / sums[k]["changed"]  # noqa: B023, E731
                best = np.take_along_axis(np.stack([of(k) for k in blind]), pick[None], 0)[0]
                diffs.append(of("oracle") - best)
        planner = (sums["planner-informed"]["success"] - sums["planner-blind"]["success"]) / n \
            if planners else np.full(pick.shape, np.nan)
        return gain, ratio, diffs[0], diffs[1], planner, ratio_b, pick

    def sums_of(idx=None):
        out = {}
        for k in used:
            cols = {"success": success[k], "changed": changed[k].view(np.uint8),
                    "steps": steps[k], "brake": brakes[k]}
            out[k] = {c: (np.asarray(v.sum(dtype=np.float64)) if idx is None
                          else v[idx].sum(axis=1, dtype=np.float64)) for c, v in cols.items()}
        return out

    gain, ratio, d_steps, d_brake, d_planner, ratio_b, pick = stats(sums_of())
    best = blind[int(pick)]
    rng = np.random.default_rng(seed)
    parts: list[tuple] = []
    for idx in resample_blocks(rng, n, n_boot):  # the same draw for every policy: paired
        parts.append(stats(sums_of(idx))[:6])
    b_gain, b_ratio, b_steps, b_brake, b_planner, b_ratio_b = (
        np.concatenate(p) for p in zip(*parts, strict=True))

    def share_interval(point, boot) -> tuple[float, float, float]:
        """(point, lo, hi): the 95 % interval over the resamples where the share is defined
        (their VOI > 0), even where the point's is not (the report says so)."""
        ok = boot[np.isfinite(boot)]
        lo, hi = np.quantile(ok, [0.025, 0.975]) if ok.size else (math.nan, math.nan)
        return float(point), float(lo), float(hi)

    return Voi(best, _interval(gain, b_gain, 100.0), share_interval(ratio, b_ratio),
               int(np.isfinite(b_ratio).sum()),
               _interval(d_steps, b_steps, 1.0 / policy_frequency),
               _interval(d_brake, b_brake, 1.0), _interval(d_planner, b_planner, 100.0),
               share_interval(ratio_b, b_ratio_b))


def _interval(point, boot, scale: float) -> tuple[float, float, float]:
    """(point, lo, hi) * scale, the 95 % percentile interval over the finite resamples (nan if
    the point is not finite: e.g. no lane change, or no courtesy measure on highway-env)."""
    point = float(point)
    ok = boot[np.isfinite(boot)]
    if not math.isfinite(point) or ok.size == 0:
        return (math.nan, math.nan, math.nan)
    lo, hi = np.quantile(ok, [0.025, 0.975])
    return (scale * point, scale * float(lo), scale * float(hi))


@dataclass(frozen=True)
class VoiSummary:
    """What is reported of one `run_voi`: each policy's summary, and the VOI."""

    policies: dict[str, PolicySummary]
    voi: Voi


def summarise_voi(s: VoiSettings, results: Mapping[str, Outcomes] | VoiSummary) -> VoiSummary:
    """The summaries of `run_voi`'s results (a `VoiSummary` is returned as it is: the report
    and the CSV row of one run share its bootstraps)."""
    if isinstance(results, VoiSummary):
        return results
    freq = float(make_config(dict(s.config))["policy_frequency"])
    return VoiSummary({name: summarise_policy(results[name], freq) for name in s.policies},
                      paired_voi({k: results[k] for k in s.policies}, seed=s.seed,
                                 policy_frequency=freq))


def voi_row(s: VoiSettings, results: Mapping[str, Outcomes] | VoiSummary) -> dict[str, Any]:
    """The numbers of one `run_voi` as a flat row (the VOI map's CSV row without its knobs):
    each policy's outcome rates in % with Wilson 95 %, best_blind, voi_success, recovered (of
    estimate) and recovered_belief (of estimate-belief) with their paired bootstrap intervals,
    the episodes."""
    summary = summarise_voi(s, results)
    row: dict[str, Any] = {}
    fin = lambda x, d: round(x, d) if math.isfinite(x) else math.nan  # noqa: E731
    for name in s.policies:
        p = summary.policies[name]
        for k in OUTCOMES:
            rate, lo, hi = p.rates[k]
            row[f"{name}_{k}"], row[f"{name}_{k}_lo"], row[f"{name}_{k}_hi"] = (
                round(100 * rate, 3), round(100 * lo, 3), round(100 * hi, 3))
        row[f"{name}_merge_s"] = fin(p.lane_change_time[0], 3)
        row[f"{name}_courtesy"] = fin(p.courtesy[0], 3)
        row[f"{name}_brake_max"] = fin(p.brake_max[0], 3)
    v = summary.voi
    row["best_blind"] = v.best_blind
    row["voi_success"], row["voi_lo"], row["voi_hi"] = (round(x, 3) for x in v.voi_success)
    row["recovered"], row["recovered_lo"], row["recovered_hi"] = (
        round(x, 4) if math.isfinite(x) else math.nan for x in v.recovered)
    row["voi_time"], row["voi_time_lo"], row["voi_time_hi"] = (fin(x, 3) for x in v.voi_time)
    row["voi_courtesy"], row["voi_courtesy_lo"], row["voi_courtesy_hi"] = (
        fin(x, 3) for x in v.voi_courtesy)
    row["voi_planner"], row["voi_planner_lo"], row["voi_planner_hi"] = (
        fin(x, 3) for x in v.voi_planner)
    row["recovered_belief"], row["recovered_belief_lo"], row["recovered_belief_hi"] = (
        fin(x, 4) for x in v.recovered_belief)
    row["episodes"] = s.episodes
    return row


def write_voi_csv(path, s: VoiSettings, results: Mapping[str, Outcomes] | VoiSummary,
                  command: str, revision: str):
    """`voi_row` as a one-row CSV (atomically), with the preset, the command and the revision."""
    import pandas as pd

    from socialdrive.atomic import atomic_write

    row = {"preset": s.config.get("preset") or "paper", **voi_row(s, results),
           "command": command, "revision": revision}
    return atomic_write(path, lambda tmp: pd.DataFrame([row]).to_csv(tmp, index=False))


def format_voi(s: VoiSettings, results: Mapping[str, Outcomes] | VoiSummary) -> str:
    """The report `socialdrive voi` prints: a table per policy, then the voi and recovered lines."""
    summary = summarise_voi(s, results)
    preset = s.config.get("preset") or "paper (default)"
    width = max(16, *(len(n) for n in s.policies))  # (a name of your own may be longer)
    lines = [f"voi: preset={preset} backend={s.backend} episodes={s.episodes} seed={s.seed} "
             f"threshold={s.threshold} (rates %, Wilson 95 %; means, bootstrap 95 %)",
             f"{'policy':<{width}} {'collision %':>22} {'success %':>22} {'neither %':>22} "
             f"{'lane change s (n)':>28} {'courtesy m/s':>23} {'max brake m/s^2':>23} "
             f"{'return':>26}"]
    pct = lambda r: f"{100 * r[0]:6.2f} [{100 * r[1]:5.2f}, {100 * r[2]:6.2f}]"  # noqa: E731
    num = lambda m: f"{m[0]:7.2f} [{m[1]:7.2f}, {m[2]:7.2f}]"  # noqa: E731
    small = lambda m: f"{m[0]:5.2f} [{m[1]:5.2f}, {m[2]:5.2f}]"  # noqa: E731
    for name in s.policies:
        p = summary.policies[name]
        lines.append(f"{name:<{width}} {pct(p.rates['collision']):>22} {pct(p.rates['success']):>22} "
                     f"{pct(p.rates['neither']):>22} {num(p.lane_change_time) + f' ({p.lane_changes})':>28} "
                     f"{small(p.courtesy):>23} {small(p.brake_max):>23} {num(p.episode_return):>26}")
    v = summary.voi
    g, r = v.voi_success, v.recovered
    lines.append(f"best_blind={v.best_blind} (voi_success: success(oracle) - best blind, points, "
                 f"paired bootstrap over episodes, {N_BOOT} resamples)")
    lines.append(f"voi_success={g[0]:+.2f} [{g[1]:+.2f}, {g[2]:+.2f}]")
    note = f" (over the {v.recovered_defined} of {N_BOOT} resamples with voi_success > 0)"
    if not g[1] > 0:
        note = (" (voi_success's interval is not above 0: no information to recover is shown, "
                "the fraction is not meaningful)")
    lines.append(f"recovered={r[0]:.3f} [{r[1]:.3f}, {r[2]:.3f}]{note} (estimate: the "
                 "intention model's network)")
    if "estimate-belief" in s.policies:
        rb = v.recovered_belief
        lines.append(f"recovered_belief={rb[0]:.3f} [{rb[1]:.3f}, {rb[2]:.3f}]{note} "
                     "(estimate-belief: the belief filter)")
    tm, c = v.voi_time, v.voi_courtesy
    lines.append(f"voi_time={tm[0]:+.3f} [{tm[1]:+.3f}, {tm[2]:+.3f}] s (mean time to the lane "
                 "change, oracle - best blind, over the episodes with one; < 0: sooner)")
    lines.append(f"voi_courtesy={c[0]:+.3f} [{c[1]:+.3f}, {c[2]:+.3f}] m/s (mean speed the TVs "
                 "lost to braking after the lane-change decision, oracle - best blind, over the "
                 "episodes with a lane change; < 0: gentler)")
    if math.isfinite(v.voi_planner[0]):
        pl = v.voi_planner
        lines.append(f"voi_planner={pl[0]:+.2f} [{pl[1]:+.2f}, {pl[2]:+.2f}] (points: "
                     "success(planner-informed) - success(planner-blind), paired bootstrap: the "
                     "intention's value to the look-ahead planner)")
    return "\n".join(lines)


#: the policies `scripted_endpoints` plays as rows beside the learners' (the VOI's own)
SCRIPTED_ROWS = VOI_POLICIES


def scripted_endpoints(name: str, ev, folder, model: str | None = None,
                       progress: bool = False) -> dict[str, float]:
    """The policy `name`'s `evaluate.endpoint_summary` on a learner's evaluation set `ev`
    (`EvalSettings`, batch backend: the episodes `evaluate_policy` plays, every episode of each
    env planned), cached in `folder/scripted/<name>.json` (keyed by the settings)."""
    import json
    from pathlib import Path

    from socialdrive.atomic import atomic_write_text
    from socialdrive.intent import load_default_model
    from socialdrive.intent.model_io import load_model
    from socialdrive.provenance import git_revision
    from socialdrive.runs.evaluate import endpoint_summary, evaluate_policy
    from socialdrive.runs.run import eval_key
    from socialdrive.sim.batch.policies import make_batch_policy

    if ev.backend != "batch":
        raise ValueError(f"the scripted policies play on the batch backend, not {ev.backend!r}")
    s = VoiSettings(episodes=ev.episodes, config=dict(ev.env_config), seed=ev.seed)
    key = {**eval_key(ev, model, ""), "policy": name,
           "planner": [s.planner_copies, s.planner_horizon]}
    key.pop("policy_sha256")
    path = Path(folder) / "scripted" / f"{name}.json"
    if path.is_file():
        cached = json.loads(path.read_text())
        if cached.get("settings") == key:
            return cached["summary"]
    intent = load_default_model("sim") if model is None else load_model(model)
    policy = batch_policy(name, s, intent, every_episode=True)
    if isinstance(policy, str):  # a gap rule: its kernel, as `iter_batch_episodes` makes it
        kernel = make_batch_policy(policy, seed=np.random.SeedSequence([ev.seed, 1]))
        policy = lambda venv: kernel(venv.sim)  # noqa: E731
    rows = evaluate_policy(None, "DQN", ev.episodes, ev.num_envs, "batch", ev.env_config,
                           None, ev.seed, progress, state_policy=policy, label=name)
    summary = endpoint_summary(rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps({"policy": name, "settings": key, "summary": summary,
                                        "revision": git_revision()},
                                       indent=1, sort_keys=True) + "\n")
    return summary
