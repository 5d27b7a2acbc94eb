"""`socialdrive bench update`: the DQN gradient update with and without `torch.compile`, measured
in one run, and whether the compiled update gives the same parameters (docs/agents.md, "torch.compile of the DQN update
12: the cost").

Every variant starts from the same agent (same seed: same weights, same replay memory of
seeded random transitions, same sampling generator), so the same `n` updates see the same
batches; the variants differ only in how the step is computed:

* `eager`: `DQNAgent.update` as training runs it;
* `compile-loss`: the TD loss (`DQNAgent.td_loss`: both networks' forward passes, the target,
  the squared error) through `torch.compile`; AOTAutograd compiles its backward too; gradient
  clipping and Adam stay eager;
* `compile-loss+adam`: the same, and Adam's step through `torch.compile` as well;
* `compile-net`: only the Q network's forward (`torch.compile(agent.q)`, the target network's
  too).

Rates are timed after a warm-up (the compile, reported apart), on `threads` torch threads, in
interleaved blocks.

`bench_batched` (`bench update --batched S1,S5,S10,S20`) sets `DQNAgent.update` against the
JAX update of `socialdrive.agents.batched` over S seeds at once (docs/agents.md, "The batched
update"): per-seed cost of an update, both sides sampling their batches from the replay memory
inside the timed blocks, in one process and interleaved.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from socialdrive.agents.dqn import DQNAgent
from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import get_method, make_agent

VARIANTS = ("eager", "compile-loss", "compile-loss+adam", "compile-net")


def filled_agent(obs_dim: int, n_actions: int, hp: Hyperparams = TABLE_I, seed: int = 0,
                 method: str = "DQN") -> DQNAgent:
    """A DQN agent whose replay memory holds `hp.buffer_size` seeded random transitions, its
    counters past `learning_starts` (the state of a run in its learning phase)."""
    agent = make_agent(get_method(method), (obs_dim,), n_actions, hp, seed=seed)
    if not isinstance(agent, DQNAgent):
        raise ValueError(f"method {method}: not a DQN (bench update times the DQN's update)")
    rng = np.random.default_rng([seed, 7])
    n = hp.buffer_size
    agent.buffer.add(rng.normal(size=(n, obs_dim)), rng.integers(0, n_actions, n),
                     rng.normal(size=n), rng.normal(size=(n, obs_dim)), rng.random(n) < 0.05)
    agent.transitions = max(hp.learning_starts, n)
    return agent


def apply_variant(agent: DQNAgent, variant: str) -> None:
    """Route `agent.update` through the compiled pieces of `variant` (in place)."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; known: {', '.join(VARIANTS)}")
    if variant in ("compile-loss", "compile-loss+adam"):
        agent.td_loss = torch.compile(agent.td_loss)  # type: ignore[method-assign]
    if variant == "compile-loss+adam":
        agent.optimizer.step = torch.compile(agent.optimizer.step)  # type: ignore[method-assign]
    if variant == "compile-net":
        agent.q = torch.compile(agent.q)  # type: ignore[assignment]
        agent.q_target = torch.compile(agent.q_target)  # type: ignore[assignment]


def _params(agent: DQNAgent) -> dict[str, torch.Tensor]:
    q = getattr(agent.q, "_orig_mod", agent.q)
    return {k: v.detach().clone() for k, v in q.state_dict().items()}


def run_variants(variants: tuple[str, ...], obs_dim: int, n_actions: int, updates: int,
                 warmup: int, rounds: int = 10, seed: int = 0, hp: Hyperparams = TABLE_I,
                 clock: Callable[[], float] = time.perf_counter) -> list[dict[str, Any]]:
    """Each variant's agent from the same start: `warmup` updates (the compile happens in the
    first), then `updates` timed ones in `rounds` interleaved blocks (variant after variant,
    so that a load that comes and goes on a shared machine weighs on all alike)."""
    agents, after_warmup = [], []
    for v in variants:
        agent = filled_agent(obs_dim, n_actions, hp, seed)
        apply_variant(agent, v)
        t0 = clock()
        for _ in range(warmup):
            agent.update()
        agents.append((agent, clock() - t0))
        after_warmup.append(_params(agent))
    timed = [0.0] * len(variants)
    cpu = [0.0] * len(variants)
    blocks = [updates // rounds + (1 if r < updates % rounds else 0) for r in range(rounds)]
    for block in blocks:
        for i, (agent, _) in enumerate(agents):
            t0, c0 = clock(), time.process_time()
            for _ in range(block):
                agent.update()
            timed[i] += clock() - t0
            cpu[i] += time.process_time() - c0
    return [{"variant": v, "warmup_s": w, "timed_s": t, "cpu_s": c,
             "updates_per_s": updates / t if t > 0 else float("inf"),
             "updates_per_cpu_s": updates / c if c > 0 else float("inf"),
             "params": _params(a), "params_after_warmup": p0, "updates": a.updates}
            for v, (a, w), t, c, p0 in zip(variants, agents, timed, cpu, after_warmup,
                                           strict=True)]


def max_abs_diff(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> float:
    if a.keys() != b.keys():
        raise ValueError(f"different parameters: {sorted(a)} vs {sorted(b)}")
    return max(float((a[k] - b[k]).abs().max()) for k in a)


def bench_update(variants: tuple[str, ...] = VARIANTS, updates: int = 2000, warmup: int = 20,
                 threads: int = 1, seed: int = 0, obs_dim: int | None = None,
                 n_actions: int | None = None, method: str = "DQN",
                 rounds: int = 10) -> dict[str, Any]:
    """Every variant from the same start; rates, ratios to `eager`, warm-up, and the largest
    parameter difference from `eager` after the same `warmup + updates` updates."""
    for name, v in (("updates", updates), ("threads", threads), ("rounds", rounds)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if isinstance(warmup, bool) or not isinstance(warmup, int) or warmup < 1:
        raise ValueError(f"warmup must be a positive integer, got {warmup!r}")
    for v in variants:
        if v not in VARIANTS:
            raise ValueError(f"unknown variant {v!r}; known: {', '.join(VARIANTS)}")
    if obs_dim is None or n_actions is None:
        obs_dim, n_actions = _method_spaces(method)
    torch.set_num_threads(threads)
    order = ("eager",) + tuple(v for v in variants if v != "eager")
    rows = run_variants(order, obs_dim, n_actions, updates, warmup, rounds, seed)
    base = rows[0]
    for r in rows:
        r["ratio"] = r["updates_per_s"] / base["updates_per_s"]
        r["cpu_ratio"] = r["updates_per_cpu_s"] / base["updates_per_cpu_s"]
        r["max_abs_diff"] = max_abs_diff(r["params"], base["params"])
        r["max_abs_diff_after_warmup"] = max_abs_diff(r["params_after_warmup"],
                                                      base["params_after_warmup"])
        r["max_abs_param"] = max(float(p.abs().max()) for p in base["params"].values())
    return {"obs_dim": obs_dim, "n_actions": n_actions, "updates": updates, "warmup": warmup,
            "threads": threads, "torch": torch.__version__, "hidden": list(TABLE_I.hidden),
            "batch_size": TABLE_I.batch_size, "rows": rows}


def _method_spaces(method: str) -> tuple[int, int]:
    """The flat observation size and action count `method` trains with (default config)."""
    from socialdrive.runs.envs import make_method_env

    env = make_method_env(get_method(method), 1)
    try:
        return int(np.prod(env.single_observation_space.shape)), int(env.single_action_space.n)
    finally:
        env.close()


def format_lines(r: dict[str, Any]) -> list[str]:
    lines = [f"DQN update: MLP {'x'.join(map(str, r['hidden']))}, batch {r['batch_size']}, "
             f"obs_dim={r['obs_dim']} n_actions={r['n_actions']}, torch {r['torch']}, "
             f"threads={r['threads']}; {r['warmup']} warm-up + {r['updates']} timed updates "
             f"per variant (interleaved blocks), same seed and batches"]
    for row in r["rows"]:
        lines.append(f"{row['variant']}: updates_per_s={row['updates_per_s']:.0f} "
                     f"ratio={row['ratio']:.3f} updates_per_cpu_s={row['updates_per_cpu_s']:.0f} "
                     f"cpu_ratio={row['cpu_ratio']:.3f} warmup_s={row['warmup_s']:.1f} "
                     f"max_abs_param_diff_after_warmup={row['max_abs_diff_after_warmup']:.3g} "
                     f"max_abs_param_diff={row['max_abs_diff']:.3g} "
                     f"(largest |param| {row['max_abs_param']:.3g})")
    return lines


# ---------------------------------------------------------------- torch against the batched JAX update
def parse_sizes(text: str) -> tuple[int, ...]:
    """`S1,S5,10` -> (1, 5, 10): seed counts, each with an optional leading S."""
    sizes = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        digits = item[1:] if item[:1] in ("S", "s") else item
        if not digits.isdigit() or int(digits) < 1:
            raise ValueError(f"--batched: {item!r} is not a seed count (e.g. S1,S5,S10,S20)")
        sizes.append(int(digits))
    if not sizes:
        raise ValueError("--batched: no seed counts (e.g. S1,S5,S10,S20)")
    return tuple(sizes)


def bench_batched(sizes: tuple[int, ...] = (1, 5, 10, 20), updates: int = 400, k: int = 8,
                  rounds: int = 5, threads: int = 1, seed: int = 0, obs_dim: int | None = None,
                  n_actions: int | None = None, method: str = "DQN",
                  hp: Hyperparams = TABLE_I, over_seeds: tuple[str, ...] = ("map", "vmap"),
                  clock: Callable[[], float] = time.perf_counter) -> dict[str, Any]:
    """Per-seed cost of a DQN update: torch's `DQNAgent.update` (one agent) against the JAX
    update of S agents at once (`batched.update_many`: `k` updates per call, as one vector step
    of `k` envs would ask for), for every S in `sizes` and every way `over_seeds` of running
    over the seeds (`batched.OVER_SEEDS`).

    Every side does `updates` per-seed updates (rounded up to a multiple of `k`) after one
    untimed call of `k` (the compile), in `rounds` interleaved blocks. Seed i of every side is
    `filled_agent(seed + i)`, so seed 0 sees the same batches on every side: its parameters
    are compared, torch against JAX (float32 rounding), and JAX alone against JAX batched
    (bitwise, within one `over_seeds`)."""
    from socialdrive.agents import batched

    for name, v in (("updates", updates), ("k", k), ("rounds", rounds), ("threads", threads)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if not sizes or any(isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in sizes):
        raise ValueError(f"sizes must be positive seed counts, got {sizes!r}")
    if not over_seeds or any(o not in batched.OVER_SEEDS for o in over_seeds):
        raise ValueError(f"over_seeds must be among {batched.OVER_SEEDS}, got {over_seeds!r}")
    if obs_dim is None or n_actions is None:
        obs_dim, n_actions = _method_spaces(method)
    torch.set_num_threads(threads)
    calls = -(-updates // k)
    updates = calls * k
    blocks = [calls // rounds + (1 if r < calls % rounds else 0) for r in range(rounds)]

    torch_agent = filled_agent(obs_dim, n_actions, hp, seed, method)
    t0 = clock()
    for _ in range(k):
        torch_agent.update()
    torch_warmup = clock() - t0

    sides = []
    for mode, n in ((o, n) for o in over_seeds for n in sizes):
        agents = [filled_agent(obs_dim, n_actions, hp, seed + i, method) for i in range(n)]
        state, cfg = batched.state_from_agents(agents), batched.config_of(agents[0])
        side = {"S": n, "over_seeds": mode, "agents": agents, "state": state, "cfg": cfg}
        t0 = clock()
        _batched_call(batched, side, k)
        side["warmup_s"] = clock() - t0
        side["timed_s"] = side["cpu_s"] = 0.0
        sides.append(side)

    torch_s = torch_cpu = 0.0
    for block in blocks:
        t0, c0 = clock(), time.process_time()
        for _ in range(block * k):
            torch_agent.update()
        torch_s += clock() - t0
        torch_cpu += time.process_time() - c0
        for side in sides:
            t0, c0 = clock(), time.process_time()
            for _ in range(block):
                _batched_call(batched, side, k)
            side["timed_s"] += clock() - t0
            side["cpu_s"] += time.process_time() - c0

    torch_params = {n: v.detach().numpy() for n, v in torch_agent.q.state_dict().items()}
    scale = max(float(np.abs(v).max()) for v in torch_params.values())
    alone: dict[str, Any] = {}
    rows = []
    for side in sides:
        seed0 = {n: np.asarray(v[0]) for n, v in side["state"].params.items()}
        if side["S"] == 1:
            alone.setdefault(side["over_seeds"], seed0)
        ref = alone.get(side["over_seeds"])
        per_seed = side["timed_s"] / (updates * side["S"])
        rows.append({"S": side["S"], "over_seeds": side["over_seeds"], "warmup_s": side["warmup_s"], "timed_s": side["timed_s"],
                     "cpu_s": side["cpu_s"], "us_per_seed_update": 1e6 * per_seed,
                     "cpu_us_per_seed_update": 1e6 * side["cpu_s"] / (updates * side["S"]),
                     "max_abs_diff_seed0_vs_torch": max(
                         float(np.abs(seed0[n] - torch_params[n]).max()) for n in seed0),
                     "seed0_equal_to_S1": (None if ref is None else all(
                         np.array_equal(seed0[n], ref[n]) for n in seed0)),
                     "updates": int(side["state"].updates[0])})
    torch_row = {"us_per_update": 1e6 * torch_s / updates,
                 "cpu_us_per_update": 1e6 * torch_cpu / updates, "warmup_s": torch_warmup,
                 "updates": torch_agent.updates}
    for row in rows:
        row["speedup_per_seed"] = torch_row["us_per_update"] / row["us_per_seed_update"]
        row["cpu_speedup_per_seed"] = (torch_row["cpu_us_per_update"]
                                       / row["cpu_us_per_seed_update"])
    import jax

    return {"obs_dim": obs_dim, "n_actions": n_actions, "updates": updates, "k": k,
            "rounds": rounds, "threads": threads, "torch": torch.__version__,
            "jax": jax.__version__, "xla_flags": " ".join(batched.XLA_CPU_FLAGS),
            "hidden": list(hp.hidden), "batch_size": hp.batch_size, "method": method,
            "max_abs_param": scale, "torch_row": torch_row, "rows": rows}


def _batched_call(batched: Any, side: dict[str, Any], k: int) -> None:
    """`k` updates of every seed of `side`: sample (each agent's generator, as
    `ReplayBuffer.sample` does), gather, update, wait for the result."""
    agents = side["agents"]
    draws = [batched.gather([a.buffer for a in agents],
                            [batched.sample_indices(a.rng, len(a.buffer), a.hp.batch_size)
                             for a in agents]) for _ in range(k)]
    stacked = batched.Batch(*(np.stack(x, axis=1) for x in zip(*draws, strict=True)))
    side["state"], losses = batched.update_many(side["state"], stacked, side["cfg"],
                                                over_seeds=side["over_seeds"])
    losses.block_until_ready()


def format_batched_lines(r: dict[str, Any]) -> list[str]:
    t = r["torch_row"]
    lines = [f"DQN update, torch against JAX over S seeds: MLP {'x'.join(map(str, r['hidden']))}, "
             f"batch {r['batch_size']}, obs_dim={r['obs_dim']} n_actions={r['n_actions']}, "
             f"method {r['method']}; torch {r['torch']} threads={r['threads']}, jax {r['jax']} "
             f"XLA_FLAGS {r['xla_flags']}; {r['updates']} timed updates per seed and side "
             f"({r['k']} per JAX call, {r['rounds']} interleaved blocks), batches sampled inside "
             f"the timing",
             f"torch: us_per_update={t['us_per_update']:.0f} "
             f"cpu_us_per_update={t['cpu_us_per_update']:.0f}"]
    for row in r["rows"]:
        equal = row["seed0_equal_to_S1"]
        lines.append(f"jax {row['over_seeds']} S={row['S']}: us_per_seed_update={row['us_per_seed_update']:.0f} "
                     f"cpu_us_per_seed_update={row['cpu_us_per_seed_update']:.0f} "
                     f"speedup_per_seed={row['speedup_per_seed']:.2f} "
                     f"cpu_speedup_per_seed={row['cpu_speedup_per_seed']:.2f} "
                     f"warmup_s={row['warmup_s']:.1f} "
                     f"seed0_max_abs_diff_vs_torch={row['max_abs_diff_seed0_vs_torch']:.3g} "
                     f"(largest |param| {r['max_abs_param']:.3g})"
                     + ("" if equal is None else f" seed0_bitwise_equal_to_S1={equal}"))
    first = [row for row in r["rows"] if row["over_seeds"] == r["rows"][0]["over_seeds"]]
    ref = next((row for row in first if row["S"] == 10), first[-1])
    lines.append(f"speedup_per_seed={ref['speedup_per_seed']:.2f} "
                 f"(jax {ref['over_seeds']} S={ref['S']} against torch, wall clock; per CPU second "
                 f"{ref['cpu_speedup_per_seed']:.2f})")
    return lines
