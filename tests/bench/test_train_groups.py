"""`bench train --groups`: the per-seed cost of a JAX group against today's trainer, by hand."""

from __future__ import annotations

from socialdrive.bench import train as bench


def test_the_ratios_are_todays_mean_over_the_groups_per_seed_cost(monkeypatch):
    """Today's trainer measured 2.0 and 4.0 s (mean 3.0); groups of 1 and 10 seeds 1.5 and
    10.0 s in all: per seed 1.5 and 1.0, speedups 2.00 and 3.00."""
    calls = []
    cost = {("torch", 1): [2.0, 4.0], ("jax", 1): [1.5], ("jax", 10): [10.0]}

    def fake(method, seeds, transitions, num_envs, update, env_config):
        calls.append((update, len(seeds), transitions))
        if transitions == 300:  # the untimed compile of each size
            return 0.0
        return cost[(update, len(seeds))].pop(0)

    monkeypatch.setattr(bench, "_group_cpu_s", fake)
    lines = bench.bench_groups("DQN", 1000, (1, 10), progress=False)
    assert calls == [("jax", 1, 300), ("torch", 1, 1000), ("jax", 1, 1000),
                     ("jax", 10, 300), ("torch", 1, 1000), ("jax", 10, 1000)]
    assert "torch S=1: cpu_s_per_seed=3.00" in lines[1]
    assert lines[2] == "jax S=1: cpu_s_per_seed=1.50 speedup_per_seed=2.00"
    assert lines[3] == "jax S=10: cpu_s_per_seed=1.00 speedup_per_seed=3.00"
    assert lines[-1].startswith("speedup_per_seed=3.00 (jax S=10")
