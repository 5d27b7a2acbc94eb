"""`socialdrive voi`: the reference policies on the same episodes and the paired value of
information."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.config import make_config
from socialdrive.sim.episode_stats import EpisodeOutcome
from socialdrive.studies.voi.value import (
    BLIND,
    VOI_POLICIES,
    VoiSettings,
    format_voi,
    paired_voi,
    run_voi,
    summarise_policy,
    voi_row,
)
from tests.cli.refusal import refused

VOI_LINE = re.compile(r"^voi_success=([+-]\d+\.\d\d) \[([+-]\d+\.\d\d), ([+-]\d+\.\d\d)\]$", re.M)


@pytest.fixture(scope="module")
def tiny():
    s = VoiSettings(episodes=60, seed=3)
    return s, run_voi(s)


def test_tiny_run_rates_add_up_and_the_voi_line_parses(tiny):
    s, results = tiny
    for name in VOI_POLICIES:
        assert len(results[name]) == 60
        p = summarise_policy(results[name], 2.0)
        assert sum(p.counts.values()) == 60
        assert sum(r[0] for r in p.rates.values()) == pytest.approx(1.0)
        for rate, lo, hi in p.rates.values():
            assert lo <= rate <= hi
    text = format_voi(s, results)
    [(g, lo, hi)] = VOI_LINE.findall(text)
    assert float(lo) <= float(g) <= float(hi)
    assert re.search(r"^recovered=\S+ \[\S+, \S+\]", text, re.M)
    assert re.search(r"^recovered_belief=\S+ \[\S+, \S+\].*the belief filter", text, re.M)
    assert re.search(r"^best_blind=(cautious|trusting|wary|planner-blind) ", text, re.M)
    row = voi_row(s, results)
    assert {"estimate-belief_success", "recovered", "recovered_belief", "recovered_belief_lo",
            "recovered_belief_hi"} <= set(row)
    assert list(row).index("recovered_belief") > list(row).index("voi_planner_hi")  # appended


def test_all_policies_see_the_same_scenarios(tiny):
    """The pairing: every policy's episode i has the scenario drawn for episode i."""
    s, results = tiny
    drawn = list(sample_scenarios(make_config({}), np.random.default_rng(s.seed), 60)["tv_intention"])
    assert len(set(drawn)) == 2
    for name in VOI_POLICIES:
        assert list(results[name].tv_yields) == [d == "yielding" for d in drawn], name


def test_the_highway_backend_pairs_too():
    s = VoiSettings(episodes=3, backend="highway", config={"duration": 4}, seed=5, planners=False)
    results = run_voi(s)
    assert set(results) == set(s.policies) == set(VOI_POLICIES) - {
        "planner-blind", "planner-informed", "planner-exact"}
    seqs = {name: tuple(results[name].tv_yields) for name in s.policies}
    assert len(set(seqs.values())) == 1 and len(seqs["oracle"]) == 3
    assert VOI_LINE.search(format_voi(s, results))


@pytest.mark.parametrize(("intention", "same_as"), [("yielding", "trusting"), ("passing", "wary")])
def test_oracle_is_the_blind_rule_that_is_right_by_construction(intention, same_as):
    """Forced yielders: oracle acts as trusting; forced passers: as wary (episode by episode),
    so oracle's success is that policy's and voi_success <= 0 only through the other's."""
    s = VoiSettings(episodes=40, config={"tv_intention": intention}, seed=1)
    results = run_voi(s)
    assert results["oracle"] == results[same_as]
    v = paired_voi(results)
    best = max(np.mean(results[k].success) for k in BLIND)
    oracle = np.mean(results["oracle"].success)
    assert v.voi_success[0] == pytest.approx(100 * (oracle - best))


def _outcomes(success):
    base = EpisodeOutcome(seed=None, tv_intention="passing", crashed=False,
                          lane_change_completed=True, success=False, merged_ahead_of_tv=False,
                          tv_ahead_at_end=False, reached_destination=False, truncated=True,
                          steps=30, episode_return=0.0, avg_speed=20.0)
    return [replace(base, success=bool(x)) for x in success]


def test_paired_voi_hand_worked():
    """cautious 1/4, wary 1/4, trusting 2/4, oracle 3/4: voi 25 points; estimate as trusting:
    recovered 0, estimate as oracle: recovered 1."""
    results = {"cautious": _outcomes([1, 0, 0, 0]), "trusting": _outcomes([1, 1, 0, 0]),
               "wary": _outcomes([0, 0, 1, 0]),
               "oracle": _outcomes([1, 1, 1, 0]), "estimate": _outcomes([1, 1, 0, 0])}
    v = paired_voi(results)
    assert v.best_blind == "trusting"
    assert v.voi_success[0] == pytest.approx(25.0)
    assert v.voi_success[1] <= 25.0 <= v.voi_success[2]
    assert v.recovered[0] == pytest.approx(0.0)
    results["estimate"] = results["oracle"]
    assert paired_voi(results).recovered == pytest.approx((1.0, 1.0, 1.0))
    assert np.isnan(v.recovered_belief[0])  # estimate-belief did not play
    # estimate-belief as the oracle on 3 of the 4 (its share 1), as trusting (0): each its own
    results["estimate-belief"] = _outcomes([1, 1, 1, 0])
    assert paired_voi(results).recovered_belief == pytest.approx((1.0, 1.0, 1.0))
    results["estimate-belief"] = _outcomes([1, 1, 0, 0])
    vb = paired_voi(results)
    assert vb.recovered_belief[0] == pytest.approx(0.0) and vb.recovered[0] == pytest.approx(1.0)
    results["estimate-belief"] = _outcomes([0, 1, 1, 0])  # 2/4: also 0, another pattern
    assert paired_voi(results).recovered_belief[0] == pytest.approx(0.0)
    del results["estimate-belief"]
    # a better wary blind rule (3/4) leaves the oracle nothing: the best of the three counts
    results["wary"] = _outcomes([1, 0, 1, 1])
    v = paired_voi(results)
    assert v.best_blind == "wary" and v.voi_success[0] == pytest.approx(0.0)


def test_paired_voi_pairs_the_episodes():
    """Oracle succeeds wherever the blind policies do and in 10 more of 200 episodes: the paired
    difference is 0 or 1, 5 points on average, with an interval well above 0 (unpaired, two
    rates near 50 % would give about +-10 points); estimate gets 5 of the 10: recovered 0.5."""
    rng = np.random.default_rng(0)
    blind = rng.integers(0, 2, 200)
    failed = np.flatnonzero(blind == 0)
    oracle, est = blind.copy(), blind.copy()
    oracle[failed[:10]] = 1
    est[failed[:5]] = 1
    results = {"cautious": _outcomes(blind), "trusting": _outcomes(blind), "wary": _outcomes(blind),
               "oracle": _outcomes(oracle), "estimate": _outcomes(est)}
    v = paired_voi(results)
    assert v.voi_success[0] == pytest.approx(5.0)
    assert 1.0 < v.voi_success[1] < 5.0 < v.voi_success[2] < 9.0
    assert v.recovered[0] == pytest.approx(0.5)
    assert v.recovered[1] < 0.5 < v.recovered[2]


def test_paired_voi_takes_the_best_blind_policy_within_each_resample():
    """Two blind rules of equal success on complementary episodes (trusting the first half,
    wary the second; cautious none), the oracle every one: in a resample with F of its n
    episodes from the first half the best blind rule succeeds max(F, n - F) / n, so the VOI is
    min(F, n - F) / n with F ~ Binomial(n, 1/2): never above 50 points. Its 95 % interval is
    worked from scipy's binomial distribution. Fixing the blind rule to the point estimate's
    (trusting) would give (n - F) / n instead, whose upper end is near 55 points."""
    from scipy.stats import binom

    n = 400
    first = np.arange(n) < n // 2
    results = {"cautious": _outcomes(np.zeros(n)), "trusting": _outcomes(first),
               "wary": _outcomes(~first), "oracle": _outcomes(np.ones(n)),
               "estimate": _outcomes(np.ones(n))}
    v = paired_voi(results)
    assert v.voi_success[0] == pytest.approx(50.0)
    m = np.arange(n // 2 + 1)  # min(F, n - F) = m: P(min <= m) = 2 P(F <= m), 1 at m = n/2
    cdf = np.minimum(1.0, 2 * binom.cdf(m, n, 0.5))
    cdf[-1] = 1.0
    lo, hi = (100 * m[np.searchsorted(cdf, q)] / n for q in (0.025, 0.975))
    assert hi == pytest.approx(50.0)
    assert v.voi_success[2] == pytest.approx(hi, abs=0.5)
    assert v.voi_success[1] == pytest.approx(lo, abs=1.0)
    fixed_hi = 100 * binom.ppf(0.975, n, 0.5) / n  # the fixed rule's upper end: 54.9
    assert v.voi_success[2] < fixed_hi - 3


def test_paired_voi_refuses_unpaired_results():
    results = {k: _outcomes([1, 0]) for k in VOI_POLICIES}
    results["oracle"] = _outcomes([1])
    with pytest.raises(ValueError, match="different numbers of episodes"):
        paired_voi(results)


def test_cli_prints_the_table_and_the_lines():
    res = CliRunner().invoke(app, ["voi", "--episodes", "20", "--config", '{"duration": 4}'])
    assert res.exit_code == 0, res.output
    for name in VOI_POLICIES:
        assert re.search(rf"^{name} ", res.output, re.M)
    assert VOI_LINE.search(res.output) and "revision: " in res.output


@pytest.mark.parametrize(("args", "needle"), [
    (["--episodes", "0"], "--episodes=0"),
    (["--episodes", "10000001"], "--episodes=10000001: must be an integer in [1, 10000000]"),
    (["--backend", "gpu"], "backend 'gpu'"),
    (["--threshold", "1.5"], "threshold=1.5"),
    (["--seed", "-1"], "seed=-1"),
    (["--config", '{"bogus": 1}'], "bogus"),
    (["--preset", "nowhere"], "nowhere"),
    (["--model", "/nonexistent/model.json"], "model.json"),
])
def test_bad_options_exit_2(args, needle):
    refused(["voi", *args], needle, absent="voi_success=")


def test_cli_csv_holds_the_printed_numbers(tmp_path):
    import pandas as pd

    out = tmp_path / "voi.csv"
    res = CliRunner().invoke(app, ["voi", "--episodes", "30", "--config", '{"duration": 4}',
                                   "--csv", str(out)])
    assert res.exit_code == 0, res.output
    row = pd.read_csv(out).iloc[0]
    assert row["preset"] == "paper" and row["episodes"] == 30 and row["revision"]
    for name in VOI_POLICIES:  # the printed table: collision %, success %, neither %
        printed = re.search(rf"^{name} +([\d.]+) \[.*?\] +([\d.]+) \[.*?\] +([\d.]+) \[", res.output,
                            re.M)
        got = [row[f"{name}_{k}"] for k in ("collision", "success", "neither")]
        assert got == pytest.approx([float(x) for x in printed.groups()], abs=0.006)
        assert sum(got) == pytest.approx(100.0)
    blind = max(row[f"{k}_success"] for k in BLIND)
    assert row["voi_success"] == pytest.approx(row["oracle_success"] - blind, abs=2e-3)  # three numbers each rounded to 3 decimals
    m = re.search(r"voi_success=([+-][\d.]+)", res.output)
    assert row["voi_success"] == pytest.approx(float(m.group(1)), abs=0.006)


def test_cli_csv_must_be_a_csv_name(tmp_path):
    refused(["voi", "--episodes", "5", "--csv", str(tmp_path / "voi.txt")], ".csv file name",
            absent="voi_success=")


# -- many episodes: bounded, streamed, in compact arrays, with the numbers of one run ---------

HUGE = ["1000000000000", "40000000", "12345678901234567890123"]


@pytest.mark.parametrize("episodes", HUGE)
def test_voi_refuses_episodes_beyond_the_bound_naming_the_option(episodes):
    refused(["voi", "--episodes", episodes], f"voi --episodes={episodes}: must be an integer "
            "in [1, 10000000]", absent="voi_success=")


@pytest.mark.parametrize("episodes", HUGE)
def test_voi_map_refuses_episodes_beyond_the_bound_naming_the_option(tmp_path, episodes):
    out = tmp_path / "map.csv"
    refused(["voi-map", "--axis", "tv_count=1,2", "--out", str(out), "--episodes", episodes],
            f"voi-map --episodes={episodes}: must be an integer in [1, 10000000]",
            absent="wrote")
    assert not out.exists()


def test_the_bound_is_the_one_the_help_shows():
    from socialdrive.cli import voi as cli_voi
    from socialdrive.studies.voi import value as voi

    assert cli_voi.MAX_EPISODES == voi.MAX_EPISODES == voi.EPISODES.hi
    with pytest.raises(ValueError, match="episodes=10000001"):
        VoiSettings(episodes=voi.MAX_EPISODES + 1)


def test_the_batch_episodes_run_a_chunk_at_a_time_with_the_numbers_of_one_lockstep(
        monkeypatch):
    """At most CHUNK envs in lockstep whatever the episodes (here 8: two chunks and four
    episodes), and every number is that of the 20 in one lockstep (the scripted policies; the
    blind and informed planners' copies are drawn over a chunk's envs, as `random`'s actions)."""
    from socialdrive.sim.batch import episodes as batch_episodes

    s = VoiSettings(episodes=20, seed=4, config={"duration": 3}, planners=False)
    whole = run_voi(s, progress=False)  # one chunk
    real, sizes = batch_episodes.BatchVectorEnv, []

    def recording(num_envs, config=None):
        sizes.append(num_envs)
        return real(num_envs, config)

    monkeypatch.setattr(batch_episodes, "BatchVectorEnv", recording)
    monkeypatch.setattr(batch_episodes, "CHUNK", 8, raising=False)
    chunked = run_voi(s, progress=False)
    assert sizes == [8, 8, 4] * len(s.policies)
    assert chunked == whole
    assert format_voi(s, chunked) == format_voi(s, whole)


def test_each_policy_keeps_22_bytes_an_episode(tiny):
    from socialdrive.studies.voi.value import EpisodeArrays

    _, results = tiny
    for name in VOI_POLICIES:
        a = results[name]
        assert isinstance(a, EpisodeArrays) and len(a) == 60
        assert sum(getattr(a, k).nbytes for k in EpisodeArrays.__slots__) == 22 * 60


def _arrays(success):
    from socialdrive.studies.voi.value import EpisodeArrays

    a = EpisodeArrays(len(success))
    a.outcome[:] = np.where(success, 1, 2)  # success, or neither
    return a


def _random_results(n, seed=0):
    rng = np.random.default_rng(seed)
    return {k: _arrays(rng.random(n) < 0.5 + 0.05 * i) for i, k in enumerate(VOI_POLICIES)}


def test_the_paired_bootstrap_is_the_one_draw_of_all_resamples_in_any_blocks(monkeypatch):
    """voi_success's interval: the quantiles of oracle - best blind over the resamples of one
    (2000, n) draw, whatever the blocks the draw is made in (the numbers of a run do not
    depend on them)."""
    from socialdrive import intervals

    n = 300
    results = _random_results(n)
    idx = np.random.default_rng(0).integers(0, n, size=(2000, n))
    means = {k: results[k].success.astype(float)[idx].mean(axis=1) for k in VOI_POLICIES}
    gain = means["oracle"] - np.max([means[k] for k in BLIND], axis=0)
    lo, hi = np.quantile(gain, [0.025, 0.975])
    for block in (1 << 22, 7 * n, 1):
        monkeypatch.setattr(intervals, "BLOCK", block, raising=False)
        v = paired_voi(results)
        assert v.voi_success[1:] == (100 * float(lo), 100 * float(hi))


def test_the_paired_bootstraps_memory_does_not_grow_with_the_episodes():
    """60k episodes, 200 resamples: the (200, 60k) draw would hold 96 MB of indices and as
    much of resampled successes per policy; a block at a time, a few BLOCKs of 8 bytes."""
    from tests.memory import peak_bytes

    results = _random_results(60_000)
    peak = peak_bytes(lambda: paired_voi(results, n_boot=200))
    assert peak < 3 * 8 * (1 << 22), peak


def test_the_cli_computes_the_bootstraps_once_for_the_report_and_the_csv(tmp_path, monkeypatch):
    from socialdrive.studies.voi import value as voi

    calls = []
    real = voi.paired_voi
    monkeypatch.setattr(voi, "paired_voi", lambda *a, **k: calls.append(1) or real(*a, **k))
    res = CliRunner().invoke(app, ["voi", "--episodes", "10", "--config", '{"duration": 4}',
                                   "--csv", str(tmp_path / "v.csv")])
    assert res.exit_code == 0, res.output
    assert len(calls) == 1
