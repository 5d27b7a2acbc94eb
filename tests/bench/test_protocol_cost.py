"""`bench protocol` and `bench update`: the protocol's runs counted by
`reproduce`'s own job list, the cost model worked by hand, the update benchmark's bookkeeping
(eager only: a compile costs seconds to minutes, docs/runs.md "What a protocol costs"; and
torch against the batched JAX update, on a small network)."""

import json

import pytest
import torch
from typer.testing import CliRunner

from socialdrive.bench.protocol_cost import (
    PREREGISTERED_PROTOCOLS,
    committed_training,
    highway_checks,
    protocol_cost,
    protocol_runs,
    schedule,
    training_estimate,
)
from socialdrive.bench.update import (
    apply_variant,
    bench_batched,
    bench_update,
    format_batched_lines,
    parse_sizes,
    run_variants,
)
from socialdrive.cli import app
from socialdrive.runs.sb3_check import METHOD as SB3_METHOD
from socialdrive.studies.learners.protocols import Protocol

runner = CliRunner()


def test_the_preregistered_protocols_have_their_runs():
    runs = protocol_runs(PREREGISTERED_PROTOCOLS)
    # by hand: interactive 3 x 20 + 10 + 10 + 4 x 5 + 3 = 103; dense 3 x 10 = 30 and its
    # aligned follow-up 10; us101 4 x 20 + 2 x 10 + 3 + 3 = 106
    assert len(runs) == 103 + 30 + 10 + 106
    assert sum(r.preset == "interactive" for r in runs) == 103
    assert sum(r.preset == "dense" for r in runs) == 40
    assert sum(r.preset == "us101" for r in runs) == 106
    count = {}
    for r in runs:
        count[(r.preset, r.label)] = count.get((r.preset, r.label), 0) + 1
    assert count[("interactive", "DQN-oracle")] == 20
    assert count[("interactive", "DQN-YI+RES")] == 10 and count[("interactive", "DQN-YI")] == 20
    assert count[("interactive", SB3_METHOD)] == 3 and count[("interactive", "A2C")] == 5
    # the highway-env check: best and worst seed of each method of each group (3 + 1 + 1 + 4
    # methods on interactive, SB3's row not checked, 3 on dense, 1 in its follow-up, 4 + 2 + 1
    # on us101)
    assert len(highway_checks(PREREGISTERED_PROTOCOLS)) == 2 * (12 + 1 + 7)


def test_schedule_is_longest_first_on_the_first_free_slot():
    # by hand, 2 slots: 5 | 4, 4+3=7, 5+3=8, 7+2=9, 8+1=9
    assert schedule([1, 3, 5, 2, 4, 3], 2) == 9
    assert schedule([1, 3, 5, 2, 4, 3], 1) == 18
    assert schedule([1, 3, 5, 2, 4, 3], 10) == 5


def test_training_estimate_by_hand():
    committed = {"wall_s": 200.0, "agent_s": 150.0, "env_s": 30.0}
    short = {"train_episodes": 100, "transitions": 1200, "env_s": 6.0, "train_s": 12.0}
    paper = {"train_episodes": 100, "transitions": 1000, "env_s": 4.0, "train_s": 10.0}
    # the same short run costs 1.2 x the CPU time on the preset: so does the long one
    assert training_estimate(committed, short, paper) == (pytest.approx(240), pytest.approx(1.2))


def _write_run(runs, method, seed, **fields):
    d = runs / method.lower().replace(" ", "-") / f"seed{seed}"
    d.mkdir(parents=True)
    (d / "run.json").write_text(json.dumps({"method": method, "episodes": 5000,
                                            "status": "done", **fields}))


def test_protocol_cost_with_measured_numbers_given(tmp_path):
    runs = tmp_path / "runs"
    for k in (0, 1, 2):
        _write_run(runs, "DQN", k, wall_s=200.0 + k, agent_s=150.0, env_s=30.0,
                   updates=90000, transitions=90200)
    _write_run(runs, "DQN", 3, wall_s=9999.0, status="stopped")  # not a finished run
    _write_run(runs, "DQN", 4, wall_s=9999.0, episodes=150)  # not 5000 episodes

    def measure(method, preset, episodes, eval_episodes, highway_episodes):
        return {"train_s": 1.0, "train_episodes": 100, "transitions": 1000, "env_s": 4.0,
                "updates": 800, "eval_s_per_episode": 0.01, "highway_s_per_episode": 0.1}

    def measure_jax(method, preset, episodes, group):
        return {"train_s_per_seed": 0.25, "group": group, "train_episodes": episodes}

    protocol = (Protocol("p", "paper", {"DQN": 2}),)
    r = protocol_cost(runs, protocol, machines=(1, 4), measure=measure, trainer="torch")
    # 2 runs of 201 s (the median) + 50 s of evaluation; 2 highway-env checks of 500 s
    assert [p["train_s"] for p in r["runs"]] == [pytest.approx(201)] * 2
    assert r["cpu_s_train"] == pytest.approx(402) and r["cpu_s_eval"] == pytest.approx(100)
    assert r["cpu_s_checks"] == pytest.approx(1000)
    assert r["wall_s"] == {1: pytest.approx(251 + 500), 4: pytest.approx(251 + 500)}
    assert r["committed"]["DQN"]["runs"] == 3
    # the batched trainer: a seed of the short group costs 1/4 of the torch run's 1.0 s, so a
    # run 201 / 4 = 50.25 s; the two seeds are one job of 2 x (50.25 + 50) = 200.5 s; the
    # check is sized for 95 % success: 1571 episodes (tests/test_intervals.py) x 0.1 s each
    r = protocol_cost(runs, protocol, machines=(1, 4), measure=measure, trainer="jax",
                      measure_jax=measure_jax)
    assert [p["train_s"] for p in r["runs"]] == [pytest.approx(50.25)] * 2
    assert r["jobs"] == 1 and r["check_episodes"] == 1571
    assert r["cpu_s_checks"] == pytest.approx(2 * 157.1)
    assert r["wall_s"] == {1: pytest.approx(200.5 + 157.1), 4: pytest.approx(200.5 + 157.1)}
    assert r["wall_s_by_protocol"] == {"p": pytest.approx(200.5 + 157.1)}
    assert protocol_cost(runs, protocol, machines=(1,), measure=measure, trainer="jax",
                         measure_jax=measure_jax, group=1)["jobs"] == 2
    # two protocols on one preset, the second trained with torch (`Protocol.update`): each
    # its own jobs and wall clock; the torch one's run at the committed 201 + 50 s
    two = protocol + (Protocol("q", "paper", {"DQN": 1}, update="torch"),)
    r = protocol_cost(runs, two, machines=(1,), measure=measure, trainer="jax",
                      measure_jax=measure_jax)
    assert [p["train_s"] for p in r["runs"]] == [pytest.approx(50.25)] * 2 + [pytest.approx(201)]
    assert r["jobs"] == 2
    assert r["wall_s_by_protocol"] == {"p": pytest.approx(200.5 + 157.1),
                                       "q": pytest.approx(251 + 157.1)}
    with pytest.raises(ValueError, match="--trainer 'tf'"):
        protocol_cost(runs, protocol, measure=measure, trainer="tf")


def test_committed_training_needs_finished_runs(tmp_path):
    with pytest.raises(ValueError, match="no finished 5000-episode run logs"):
        committed_training(tmp_path)
    r = runner.invoke(app, ["bench", "protocol", "--runs", str(tmp_path)])
    assert r.exit_code == 2 and "no finished" in r.output
    r = runner.invoke(app, ["bench", "protocol", "--machines", "1,x"])
    assert r.exit_code == 2 and "--machines" in r.output


def test_bench_update_bookkeeping_eager():
    torch.set_num_threads(1)
    a, b = run_variants(("eager", "eager"), 4, 2, updates=5, warmup=1, rounds=2)
    assert a["updates"] == b["updates"] == 6  # every call an update (past learning_starts)
    # same seed: same weights, memory and batches -> the same parameters, bit for bit
    assert all(torch.equal(a["params"][k], b["params"][k]) for k in a["params"])
    r = bench_update(("eager",), updates=3, warmup=1, obs_dim=4, n_actions=2, rounds=3)
    (row,) = r["rows"]
    assert row["ratio"] == 1.0 and row["max_abs_diff"] == row["max_abs_diff_after_warmup"] == 0.0
    with pytest.raises(ValueError, match="updates"):
        bench_update(("eager",), updates=0, obs_dim=4, n_actions=2)
    with pytest.raises(ValueError, match="unknown variant"):
        bench_update(("jit",), obs_dim=4, n_actions=2)
    with pytest.raises(ValueError, match="unknown variant"):
        apply_variant(None, "jit")


def test_bench_update_batched_bookkeeping():
    from socialdrive.agents.hyperparams import TABLE_I

    hp = TABLE_I.replace(hidden=(16,), buffer_size=64)
    r = bench_batched((1, 3), updates=10, k=4, rounds=2, obs_dim=4, n_actions=2, hp=hp)
    assert r["updates"] == 12  # rounded up to a multiple of k
    assert r["torch_row"]["updates"] == 16  # + one untimed call's worth
    assert [(row["over_seeds"], row["S"]) for row in r["rows"]] == [
        ("map", 1), ("map", 3), ("vmap", 1), ("vmap", 3)]
    for row in r["rows"]:
        assert row["updates"] == 16
        if row["over_seeds"] == "map":
            assert row["seed0_equal_to_S1"] is True  # seed 0 alone or with 2 companions
        assert row["max_abs_diff_seed0_vs_torch"] < 1e-5 * max(1.0, r["max_abs_param"])
    lines = format_batched_lines(r)
    assert lines[-1].startswith("speedup_per_seed=") and "map S=3" in lines[-1]  # no S=10
    assert parse_sizes("S1, s5,10") == (1, 5, 10)
    for bad in ("S0", "x", ","):
        with pytest.raises(ValueError, match="--batched"):
            parse_sizes(bad)
    res = runner.invoke(app, ["bench", "update", "--batched", "S1,Sx"])
    assert res.exit_code == 2 and "--batched" in res.output
