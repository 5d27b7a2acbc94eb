"""`socialdrive bench train`: env steps/s and gradient updates/s of a short training run."""

from __future__ import annotations

import tempfile

from socialdrive.runs.train import TrainSettings, train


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
