"""The VOI's endpoints beyond success (time to merge, courtesy) and the planners in `socialdrive
voi`: hand-worked values, a plain loop over the resamples of one draw, the planners' refusal on
highway-env, and the CSV against the printed lines."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.studies.voi.value import (
    BLIND,
    PLANNERS,
    EpisodeArrays,
    VoiSettings,
    paired_voi,
    summarise_policy,
)
from tests.cli.refusal import refused

NAMES = ("cautious", "trusting", "wary", "planner-blind", "oracle", "estimate")


def _arrays(success, steps, brake):
    a = EpisodeArrays(len(success))
    a.outcome[:] = np.where(np.asarray(success, bool), 1, 2)  # success, or neither
    a.lane_change_step[:] = steps
    a.courtesy[:] = brake
    return a


def test_time_and_courtesy_hand_worked():
    """Best blind by success: planner-blind (3/4). Its lane changes at steps 2, 4, 6 (mean
    4 steps = 2 s at 2 Hz) and brakes 1, 2, 3 (mean 2); oracle's at steps 2, 2 (1 s), brakes
    0.5, 1.5 (mean 1.0): voi_time = -1 s, voi_courtesy = -1 m/s. The episode without a lane
    change counts in neither mean (its brake value is ignored)."""
    none = [0, 0, 0, 0]
    results = {
        "cautious": _arrays([1, 0, 0, 0], [3, 0, 0, 0], none),
        "trusting": _arrays([1, 1, 0, 0], [1, 1, 0, 0], none),
        "wary": _arrays([1, 1, 0, 0], [5, 5, 0, 0], none),
        "planner-blind": _arrays([1, 1, 1, 0], [2, 4, 6, 0], [1, 2, 3, 9]),
        "oracle": _arrays([1, 1, 0, 0], [2, 0, 2, 0], [0.5, 7, 1.5, 7]),
        "estimate": _arrays([1, 0, 0, 0], [2, 0, 0, 0], none),
    }
    v = paired_voi(results, policy_frequency=2.0)
    assert v.best_blind == "planner-blind"
    assert v.voi_success[0] == pytest.approx(-25.0)
    assert v.voi_time[0] == pytest.approx(-1.0)
    assert v.voi_courtesy[0] == pytest.approx(-1.0)
    assert v.voi_time[1] <= v.voi_time[0] <= v.voi_time[2]
    p = summarise_policy(results["planner-blind"], 2.0)
    assert p.lane_change_time[0] == pytest.approx(2.0) and p.courtesy[0] == pytest.approx(2.0)
    # without planner-blind the best blind is trusting (2/4, preferred on the tie with wary):
    # time 0.5 s, courtesy 0 -> voi_time +0.5, voi_courtesy +1
    del results["planner-blind"]
    v = paired_voi(results, policy_frequency=2.0)
    assert v.best_blind == "trusting"
    assert v.voi_time[0] == pytest.approx(0.5) and v.voi_courtesy[0] == pytest.approx(1.0)


def test_time_and_courtesy_intervals_are_a_loop_over_the_resamples_of_one_draw():
    """The reference: one (2000, n) draw, and per resample a plain loop: the best blind policy
    of that resample by success (ties: trusting, then BLIND's order), then the oracle's mean
    over its resampled episodes with a lane change minus that policy's."""
    n, rng = 120, np.random.default_rng(4)
    results = {}
    for i, k in enumerate(NAMES):
        success = rng.random(n) < 0.4 + 0.08 * i
        steps = np.where(rng.random(n) < 0.8, rng.integers(1, 30, n), 0)
        results[k] = _arrays(success, steps, rng.random(n) * 4)
    v = paired_voi(results, policy_frequency=2.0)
    idx = np.random.default_rng(0).integers(0, n, size=(2000, n))
    order = sorted(BLIND, key=lambda k: k != "trusting")
    times, brakes = [], []
    for r in idx:
        rates = [results[k].success[r].mean() for k in order]
        best = order[int(np.argmax(rates))]

        def mean(k, what, r=r):
            has = results[k].lane_change_step[r] > 0
            values = (results[k].lane_change_step[r] / 2.0 if what == "time"
                      else results[k].courtesy[r].astype(float))
            return values[has].mean()

        times.append(mean("oracle", "time") - mean(best, "time"))
        brakes.append(mean("oracle", "brake") - mean(best, "brake"))
    np.testing.assert_allclose(v.voi_time[1:], np.quantile(times, [0.025, 0.975]), rtol=1e-12)
    np.testing.assert_allclose(v.voi_courtesy[1:], np.quantile(brakes, [0.025, 0.975]),
                               rtol=1e-12)


def test_courtesy_is_nan_without_the_measure():
    """highway-env gives no courtesy measure: nan, not 0."""
    results = {k: _arrays([1, 0], [1, 2], [np.nan, np.nan]) for k in NAMES}
    v = paired_voi(results)
    assert all(np.isnan(v.voi_courtesy)) and np.isfinite(v.voi_time[0])
    assert np.isnan(summarise_policy(results["oracle"], 2.0).courtesy[0])


def test_the_planners_are_refused_on_highway_naming_the_option():
    refused(["voi", "--episodes", "2", "--backend", "highway"], "--no-planners", "batch",
            absent="voi_success=")
    with pytest.raises(ValueError, match="--no-planners"):
        VoiSettings(episodes=2, backend="highway")
    assert VoiSettings(episodes=2, backend="highway", planners=False).policies == (
        "cautious", "trusting", "wary", "oracle", "estimate", "estimate-belief")


def test_cli_prints_and_writes_the_three_endpoints(tmp_path):
    import pandas as pd

    out = tmp_path / "voi.csv"
    res = CliRunner().invoke(app, ["voi", "--episodes", "40", "--preset", "interactive",
                                   "--planner-copies", "4", "--csv", str(out)])
    assert res.exit_code == 0, res.output
    row = pd.read_csv(out).iloc[0]
    for name in PLANNERS:
        assert re.search(rf"^{name} +[\d.]+ \[", res.output, re.M), name
        assert 0 <= row[f"{name}_success"] <= 100
    for key in ("voi_time", "voi_courtesy", "voi_planner"):
        m = re.search(rf"^{key}=([+-][\d.]+) \[([+-][\d.]+), ([+-][\d.]+)\]", res.output, re.M)
        assert m, key
        got = [row[key], row[f"{key}_lo"], row[f"{key}_hi"]]
        assert got == pytest.approx([float(x) for x in m.groups()], abs=6e-4)
        assert got[1] <= got[0] <= got[2]
    assert row["best_blind"] in BLIND
    assert row["planner-exact_courtesy"] >= 0 and row["oracle_merge_s"] > 0


def test_voi_planner_is_the_paired_difference_of_the_two_planners():
    """planner-informed 3/4, planner-blind 1/4 on the same episodes: +50 points; its interval
    the quantiles of the same difference over the resamples of one (2000, n) draw."""
    n, rng = 80, np.random.default_rng(7)
    results = {k: _arrays(rng.random(n) < 0.5, np.ones(n), np.zeros(n)) for k in NAMES}
    results["planner-informed"] = _arrays(rng.random(n) < 0.8, np.ones(n), np.zeros(n))
    v = paired_voi(results)
    blind = results["planner-blind"].success
    informed = results["planner-informed"].success
    assert v.voi_planner[0] == pytest.approx(100 * (informed.mean() - blind.mean()))
    idx = np.random.default_rng(0).integers(0, n, size=(2000, n))
    diffs = 100 * (informed[idx].mean(axis=1) - blind[idx].mean(axis=1))
    np.testing.assert_allclose(v.voi_planner[1:], np.quantile(diffs, [0.025, 0.975]), rtol=1e-12)
    del results["planner-informed"]
    assert np.isnan(paired_voi(results).voi_planner).all()
