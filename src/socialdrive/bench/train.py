"""`socialdrive bench train`: env steps/s and gradient updates/s of a short training run, and
the per-seed cost of training several seeds as one group with the JAX update."""

from __future__ import annotations

import tempfile
import time

from socialdrive.progress import Progress
from socialdrive.runs.train import TrainSettings, train, train_group


def bench_train(method: str, transitions: int, num_envs: int = 1, backend: str = "batch",
                model: str | None = None) -> list[str]:
    """Train `method` for `transitions` environment transitions (after the random warm-up)."""
    if transitions < 1:
        raise ValueError(f"transitions must be positive, got {transitions}")
    with tempfile.TemporaryDirectory() as tmp:
        s = TrainSettings(method, episodes=10**6, num_envs=num_envs, backend=backend,
                          checkpoint_every=10**6, model=model, tensorboard=False)
        t = train(s, tmp, progress=False, max_transitions=transitions).timing
    env_rate = t["transitions"] / t["env_s"] if t["env_s"] else float("inf")
    upd_rate = t["updates"] / t["agent_s"] if t["agent_s"] else float("inf")
    return [f"method={method} backend={backend} num_envs={num_envs}",
            f"transitions={t['transitions']} updates={t['updates']} wall_s={t['wall_s']:.2f}",
            f"env_time_s={t['env_s']:.2f} agent_time_s={t['agent_s']:.2f}",
            f"env_steps_per_s={env_rate:.0f}",
            f"updates_per_s={upd_rate:.0f}"]


def _group_cpu_s(method: str, seeds: list[int], transitions: int, num_envs: int, update: str,
                 env_config: dict | None) -> float:
    """CPU seconds of this process to train `seeds` as one group for `transitions`
    transitions each (the random warm-up included), in a scratch folder."""
    with tempfile.TemporaryDirectory() as tmp:
        group = [TrainSettings(method, seed=s, episodes=10**6, num_envs=num_envs,
                               checkpoint_every=10**6, env_config=dict(env_config or {}),
                               tensorboard=False, update=update) for s in seeds]
        t0 = time.process_time()
        train_group(group, tmp, progress=False, max_transitions=transitions)
        return time.process_time() - t0


def bench_groups(method: str = "DQN", transitions: int = 2000, sizes: tuple[int, ...] = (1, 5, 10, 20),
                 num_envs: int = 8, env_config: dict | None = None,
                 progress: bool = True) -> list[str]:
    """Per-seed CPU cost of training S seeds as one group with the JAX update, for each S of
    `sizes`, against today's trainer (one seed, the torch update), measured in one run: each
    group's measurement follows one of today's, and the ratio of each is against the mean of
    today's. Each group size is compiled first (a short untimed group), as a long run pays it
    once. The last line: speedup_per_seed (S = 10, or the largest S below it)."""
    if transitions < 1 or not sizes or any(s < 1 for s in sizes):
        raise ValueError("transitions and the group sizes must be positive")
    bar = Progress(2 * len(sizes), "bench train", unit="measurement", enabled=progress)
    torch_s, jax_s = [], {}
    for size in sizes:
        _group_cpu_s(method, list(range(size)), 300, num_envs, "jax", env_config)  # compile
        torch_s.append(_group_cpu_s(method, [0], transitions, num_envs, "torch", env_config))
        bar.update(1)
        jax_s[size] = _group_cpu_s(method, list(range(size)), transitions, num_envs, "jax",
                                   env_config) / size
        bar.update(1)
    bar.close()
    today = sum(torch_s) / len(torch_s)
    lines = [f"method={method} num_envs={num_envs} transitions_per_seed={transitions} "
             f"(CPU seconds of this process; the warm-up's random transitions included)",
             f"torch S=1: cpu_s_per_seed={today:.2f} (mean of {len(torch_s)}: "
             f"{', '.join(f'{t:.2f}' for t in torch_s)})"]
    for size, cost in jax_s.items():
        lines.append(f"jax S={size}: cpu_s_per_seed={cost:.2f} speedup_per_seed={today / cost:.2f}")
    pick = max((s for s in sizes if s <= 10), default=min(sizes))
    lines.append(f"speedup_per_seed={today / jax_s[pick]:.2f} (jax S={pick} against today's "
                 f"trainer, CPU time)")
    return lines
