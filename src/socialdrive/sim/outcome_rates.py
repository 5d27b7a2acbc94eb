"""Outcome rates of many episodes, per TV intention, with Wilson 95 % intervals."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable

import gymnasium as gym

from socialdrive.intervals import wilson
from socialdrive.progress import Progress
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.episode_stats import OUTCOMES, EpisodeOutcome, outcome_rates
from socialdrive.sim.episodes import run_episode

#: the rates of a row: the three outcomes, and the share of episodes the TV yielded in
RATES = (*OUTCOMES, "tv_yielded")


def run_many(policy_factory: Callable[[int], Callable], seeds: Iterable[int],
             config: dict | None = None, progress: bool = True) -> list[EpisodeOutcome]:
    """One episode per seed (the policy made fresh from the seed), on the highway-env backend."""
    env = gym.make(ENV_ID, config=dict(config or {}))
    seeds = list(seeds)
    bar = Progress(len(seeds), "episodes", enabled=progress)
    out = []
    for s in seeds:
        out.append(run_episode(env, policy_factory(s), seed=s))
        bar.update(1)
    bar.close()
    return out


def summarise(outcomes: list[EpisodeOutcome]) -> list[dict]:
    """Rows per intention and overall: n, each rate and its Wilson interval, mean return and speed."""
    groups = {"all": outcomes}
    for intention in ("yielding", "passing"):
        groups[intention] = [o for o in outcomes if o.tv_intention == intention]
    rows = []
    for name, group in groups.items():
        n = len(group)
        row: dict = {"tv": name, "n": n}
        rates = outcome_rates(Counter(o.outcome for o in group), n)
        k = sum(o.merged_ahead_of_tv and not o.crashed for o in group)
        rates["tv_yielded"] = (k / n if n else float("nan"), *wilson(k, n))
        for rate in RATES:
            row[rate], row[f"{rate}_lo"], row[f"{rate}_hi"] = rates[rate]
        row["avg_return"] = sum(o.episode_return for o in group) / n if n else float("nan")
        row["avg_speed"] = sum(o.avg_speed for o in group) / n if n else float("nan")
        rows.append(row)
    return rows


def format_rates(rows: list[dict], title: str = "") -> str:
    """A plain-text table of `summarise` rows."""
    lines = [title] if title else []
    lines.append(f"{'tv':<9} {'n':>5}  {'collision':>18}  {'success':>18}  {'neither':>18}  "
                 f"{'tv yielded':>18}  {'return':>7}  {'speed':>6}")
    for r in rows:
        cells = "  ".join(
            f"{100 * r[k]:5.1f} [{100 * r[k + '_lo']:4.1f},{100 * r[k + '_hi']:5.1f}]"
            for k in ("collision", "success", "neither", "tv_yielded"))
        lines.append(f"{r['tv']:<9} {r['n']:>5}  {cells}  {r['avg_return']:7.2f}  {r['avg_speed']:6.2f}")
    return "\n".join(lines)
