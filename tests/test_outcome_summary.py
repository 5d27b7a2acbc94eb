"""One outcome summary: an episode's outcome (collision, else success, else neither) and its
rates with Wilson 95 % intervals are the same in evaluation, the backends' parity and the VOI,
on the same episodes, and equal hand counts with scipy's Wilson interval."""

from __future__ import annotations

import pytest
from scipy.stats import binomtest

from socialdrive.runs.evaluate import summarise as evaluation_summary
from socialdrive.sim.episode_stats import EpisodeOutcome, outcome_of
from socialdrive.sim.outcome_rates import summarise as parity_summary
from socialdrive.studies.voi.value import summarise_policy


def _episode(i: int, crashed: bool, success: bool) -> EpisodeOutcome:
    return EpisodeOutcome(seed=i, tv_intention="yielding" if i % 2 else "passing", crashed=crashed,
                          lane_change_completed=success, success=success,
                          merged_ahead_of_tv=success, tv_ahead_at_end=False,
                          reached_destination=False, truncated=not crashed, steps=5,
                          episode_return=float(i), avg_speed=20.0, lane_change_step=3 if success else None)


#: 7 collisions, 31 successes, 12 neither: 50 episodes
EPISODES = ([_episode(i, True, False) for i in range(7)]
            + [_episode(7 + i, False, True) for i in range(31)]
            + [_episode(38 + i, False, False) for i in range(12)])
COUNTS = {"collision": 7, "success": 31, "neither": 12}


def test_the_outcome_of_an_episode():
    assert outcome_of(True, False) == "collision"
    assert outcome_of(True, True) == "collision"  # a crash is a collision whatever came before
    assert outcome_of(False, True) == "success"
    assert outcome_of(False, False) == "neither"


def _scipy(k: int, n: int) -> tuple[float, float, float]:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return k / n, ci.low, ci.high


@pytest.mark.parametrize("outcome", sorted(COUNTS))
def test_evaluation_parity_and_voi_give_the_same_rates_and_intervals(outcome):
    want = _scipy(COUNTS[outcome], len(EPISODES))
    rows = [{"crashed": o.crashed, "success": o.success, "return": o.episode_return,
             "avg_speed": o.avg_speed} for o in EPISODES]
    ev = evaluation_summary(rows)
    got_eval = tuple(ev[f"{outcome}_rate{s}"] for s in ("", "_lo", "_hi"))
    par = next(r for r in parity_summary(EPISODES) if r["tv"] == "all")
    got_parity = tuple(par[f"{outcome}{s}"] for s in ("", "_lo", "_hi"))
    got_voi = summarise_policy(EPISODES, policy_frequency=1.0).rates[outcome]
    for got in (got_eval, got_parity, got_voi):
        assert got == pytest.approx(want, abs=1e-12)
