"""Evaluate a trained policy: greedy episodes on evaluation seeds disjoint from training's.

The episode set depends only on (`seed`, `num_envs`, `episodes`), never on the policy: the
vector env is reset once with `seed` (env i gets `seed + i`, far above every training seed),
each env then draws its episodes from its own stream, and env i contributes its first
`quota_i` episodes (the quotas split `episodes` as evenly as possible). So every method is
evaluated on the same initial conditions.

Metrics, as the paper defines them (docs/runs.md, "Metrics and intervals"): collision rate, success
rate (lane change completed, no collision), the third outcome *neither*, average episode
reward (return), average speed (the AV's mean speed over an episode's steps, averaged over
episodes).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from socialdrive.agents.base import Agent
from socialdrive.agents.methods import Method, get_method
from socialdrive.agents.observations import env_config as scenario_config
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, integer
from socialdrive.intervals import bootstrap_mean, t_interval
from socialdrive.progress import Progress
from socialdrive.runs.envs import make_method_env
from socialdrive.sim.episode_stats import RecordEpisodes, outcome_of, outcome_rates

EVAL_SEED = 2_000_000_000
EPISODE_KEYS = ("return", "length", "crashed", "success", "neither", "avg_speed", "tv_intention",
                "lane_change_s", "courtesy")

#: EvalSettings' declared bounds (`socialdrive.bounds`)
EVAL_BOUNDS = {"episodes": POSITIVE_INTEGER, "num_envs": POSITIVE_INTEGER, "seed": integer(0)}


@dataclass
class EvalSettings:
    """The settings of a run's evaluation (with the policy file's sha256, its cache key)."""

    episodes: int = 5000
    num_envs: int = 100
    backend: str = "batch"
    seed: int = EVAL_SEED
    env_config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_bounds(self, EVAL_BOUNDS)


def quotas(episodes: int, num_envs: int) -> np.ndarray:
    q = np.full(num_envs, episodes // num_envs)
    q[: episodes % num_envs] += 1
    return q


def evaluate_policy(agent: Agent | None, method: str | Method, episodes: int = 5000,
                    num_envs: int = 16, backend: str = "batch",
                    env_config: dict[str, Any] | None = None, model=None,
                    seed: int = EVAL_SEED, progress: bool = False,
                    state_policy: Callable[[Any], np.ndarray] | None = None,
                    label: str | None = None, estimator: Any = None) -> list[dict[str, Any]]:
    """Run `episodes` greedy episodes; one dict per episode (keys `EPISODE_KEYS`).

    `agent` is a policy on `method`'s observations; or, with `agent` None, `state_policy` is
    a scripted policy of the simulator's state (batch backend: called with the batch vector
    env, as `sim.batch.episodes.iter_batch_episodes` calls one), played on the same episodes
    (`label` names it in the progress line). `estimator` (`agents.estimators`): the P(yield) a
    DQN-YI method sees, in place of its own network's or filter's. Each row also has the time to
    the lane change (`lane_change_s`, s; nan without one) and, on the batch backend, the
    courtesy measure (`courtesy`, m/s: the speed the TVs lost to braking from the AV's
    lane-change decision on, `BatchSimulator.tv_brake_loss`; nan without a lane change and on
    highway-env), as the VOI study defines them."""
    check_bounds({"episodes": episodes, "num_envs": num_envs},
                 {"episodes": POSITIVE_INTEGER, "num_envs": POSITIVE_INTEGER})
    torch.set_num_threads(1)  # small networks: one thread is fastest (see train.py)
    m = get_method(method) if isinstance(method, str) else method
    num_envs = min(num_envs, episodes)
    env = RecordEpisodes(make_method_env(m, num_envs, backend, env_config, model,
                                         estimator=estimator))
    sim = getattr(env.unwrapped, "sim", None)  # the batch backend's simulator
    if (agent is None) == (state_policy is None):
        raise ValueError("evaluate_policy: give an agent or a state_policy, one of them")
    if state_policy is not None:
        if sim is None:
            raise ValueError(f"a scripted policy reads the batch backend's state, not "
                             f"{backend!r}'s")
        venv = env.unwrapped
        act = lambda obs: state_policy(venv)  # noqa: E731
    else:
        act = lambda obs: agent.act(obs, deterministic=True)  # noqa: E731
    label = label or m.name
    frequency = float(scenario_config(env)["policy_frequency"])  # decisions a second
    quota = quotas(episodes, num_envs)
    count = np.zeros(num_envs, dtype=int)
    rows: list[dict[str, Any]] = []
    bar = Progress(episodes, f"evaluate {label}") if progress else None
    try:
        obs, _ = env.reset(seed=seed)
        while len(rows) < episodes:
            obs, *_ = env.step(act(obs))
            for i, o in env.finished:
                if count[i] < quota[i]:
                    changed = o.lane_change_step is not None
                    rows.append({"return": o.episode_return, "length": o.steps,
                                 "crashed": o.crashed, "success": o.success,
                                 "neither": o.outcome == "neither",
                                 "avg_speed": o.avg_speed, "tv_intention": o.tv_intention,
                                 "lane_change_s": (o.lane_change_step / frequency if changed
                                                   else math.nan),
                                 "courtesy": (float(sim.ended_tv_brake_loss[i])
                                              if changed and sim is not None else math.nan),
                                 "env": i, "index": int(count[i])})
                    if bar is not None:
                        bar.update(1)
                count[i] += 1
    finally:
        if bar is not None:
            bar.close()
        env.close()
    rows.sort(key=lambda r: (r["env"], r["index"]))
    return rows


def summarise(rows: Sequence[dict[str, Any]], boot_seed: int = 0) -> dict[str, float]:
    """Rates with Wilson 95 % intervals, means with percentile-bootstrap 95 % intervals."""
    n = len(rows)
    if n == 0:
        raise ValueError("summarise: no episodes")
    out: dict[str, float] = {"episodes": n}
    counts = Counter(outcome_of(bool(r["crashed"]), bool(r["success"])) for r in rows)
    for outcome, (rate, lo, hi) in outcome_rates(counts, n).items():
        name = f"{outcome}_rate"
        out[name], out[f"{name}_lo"], out[f"{name}_hi"] = rate, lo, hi
    for name, key in (("avg_reward", "return"), ("avg_speed", "avg_speed")):
        x = np.array([float(r[key]) for r in rows])
        lo, hi = bootstrap_mean(x, seed=boot_seed)
        out[name], out[f"{name}_lo"], out[f"{name}_hi"] = float(x.mean()), lo, hi
    return out


METRICS = ("collision_rate", "success_rate", "neither_rate", "avg_reward", "avg_speed")
RATES = ("collision_rate", "success_rate", "neither_rate")

def pool_seeds(per_seed: Sequence[Mapping[str, float]],
               names: Sequence[str] = METRICS) -> dict[str, float]:
    """Across training seeds: the mean of the per-seed values of each of `names`, with a
    Student-t 95 % interval over seeds (the seed-to-seed spread, which pooling the episodes
    would hide); a value that is nan for a seed (a mean over no episode) is left out of that
    name's. One seed: its own intervals."""
    if not per_seed:
        raise ValueError("pool_seeds: no seeds")
    if len(per_seed) == 1:
        return dict(per_seed[0])
    out: dict[str, float] = {"episodes": int(sum(s["episodes"] for s in per_seed))}
    for name in names:
        x = np.array([s[name] for s in per_seed], dtype=float)
        x = x[np.isfinite(x)]
        if x.size < 2:
            v = float(x[0]) if x.size else math.nan
            out[name] = out[f"{name}_lo"] = out[f"{name}_hi"] = v
            continue
        mean, lo, hi = t_interval(x)
        if name in RATES:
            lo, hi = max(0.0, lo), min(1.0, hi)
        out[name], out[f"{name}_lo"], out[f"{name}_hi"] = mean, lo, hi
    return out


#: the endpoints beyond the rates (`endpoint_summary`): (key, the row's field it averages, label)
ENDPOINT_MEANS = (("time_to_merge", "lane_change_s", "time to merge s"),
                  ("courtesy", "courtesy", "courtesy m/s"))


def endpoint_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """`evaluate.summarise`'s rates and means, and the time to merge and courtesy: their means
    over the episodes with a lane change (bootstrap 95 %), and how many those are."""
    out = dict(summarise(rows))
    for key, name, _ in ENDPOINT_MEANS:
        x = np.array([float(r[name]) for r in rows], dtype=float)
        x = x[np.isfinite(x)]
        out[f"{key}_n"] = int(x.size)
        if x.size:
            lo, hi = bootstrap_mean(x)
            out[key], out[f"{key}_lo"], out[f"{key}_hi"] = float(x.mean()), lo, hi
        else:
            out[key] = out[f"{key}_lo"] = out[f"{key}_hi"] = math.nan
    return out
