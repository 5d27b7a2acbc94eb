"""Benchmark: env steps/s of LaneChange-v0 with the numpy observation vs highway-env's stock one."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from socialdrive.progress import Progress
from socialdrive.sim.constants import ENV_ID

STOCK_OBSERVATION = {"type": "Kinematics"}


def steps_per_second(config: dict, steps: int, seed: int = 0,
                     progress: Progress | None = None) -> float:
    """Env steps/s over `steps` steps of seeded random actions (resets included); `progress`
    counts each step (a counter's increment: nothing next to an env step)."""
    env = gym.make(ENV_ID, config=config)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 5, size=steps)
    env.reset(seed=seed)
    episode = 0
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(int(a))
        if progress is not None:
            progress.update(1)
        if term or trunc:
            episode += 1
            env.reset(seed=seed + episode)
    return steps / (time.perf_counter() - start)


def bench_observation(steps: int, progress: bool = True) -> dict[str, float]:
    """Both variants in one run, interleaved halves to even out machine noise."""
    half = max(steps // 2, 1)
    fast, stock = [], []
    bar = Progress(4 * half, "bench obs", unit="step", enabled=progress)
    for s in (0, 1):  # fast, stock, fast, stock
        fast.append(steps_per_second({}, half, seed=s, progress=bar))
        stock.append(steps_per_second({"observation": STOCK_OBSERVATION}, half, seed=s,
                                      progress=bar))
    bar.close()
    fast_rate = 2 * half / sum(half / r for r in fast)
    stock_rate = 2 * half / sum(half / r for r in stock)
    return {"fast": fast_rate, "stock": stock_rate, "speedup": fast_rate / stock_rate}


def _vector_rate(backend: str, num_envs: int, steps: int, seed: int,
                 config: dict | None = None, progress: Progress | None = None) -> float:
    """Env steps/s of `steps` vector steps of seeded random actions (autoresets included)."""
    from socialdrive.sim.vector import make_vec

    env = make_vec(num_envs, backend=backend, config=config, seed=seed)
    env.reset()
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 5, size=(steps, num_envs))
    env.step(actions[0])  # warm-up
    if progress is not None:
        progress.update(1)
    start = time.perf_counter()
    for a in actions[1:]:
        env.step(a)
        if progress is not None:
            progress.update(1)
    return (steps - 1) * num_envs / (time.perf_counter() - start)


def _bytes_per_env(backend: str, num_envs: int, seed: int, config: dict | None = None) -> float:
    """Python heap (tracemalloc) held by a reset and stepped vector env, per environment."""
    import gc
    import tracemalloc

    from socialdrive.sim.vector import make_vec

    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    env = make_vec(num_envs, backend=backend, config=config, seed=seed)
    env.reset()
    env.step(np.ones(num_envs, dtype=np.int64))
    held = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    del env
    return held / num_envs


def bench_backends(backends: list[str], num_envs: int, steps: dict[str, int],
                   seed: int = 0, config: dict | None = None,
                   progress: bool = True) -> dict[str, dict[str, float]]:
    """Env steps/s and bytes per env of each backend on the env `config` (overrides; None: the
    default scenario), measured in one run; progress in vector steps on stderr."""
    out = {}
    bar = Progress(sum(steps[b] for b in backends), "bench env", unit="vector step",
                   enabled=progress)
    for backend in backends:
        out[backend] = {"steps_per_s": _vector_rate(backend, num_envs, steps[backend], seed, config,
                                                    progress=bar),
                        "bytes_per_env": _bytes_per_env(backend, num_envs, seed, config)}
    bar.close()
    return out
