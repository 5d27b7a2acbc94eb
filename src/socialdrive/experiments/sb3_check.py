"""A check on our DQN: Stable-Baselines3's DQN with Table I's hyperparameters, same env.

SB3 is configured to do what ours does: `learning_starts` random transitions, then epsilon
fixed at 0.1 (initial = final = 0.1), one gradient step per transition, target copy every
1000 steps, replay memory 2000, batch 32, gamma 0.9, Adam at 1e-3, a 2 x 256 ReLU MLP,
gradient norm 10. One difference cannot be configured: SB3's loss is Huber (smooth L1), ours
the paper's squared error. Training stops after `episodes` episodes (SB3's
`StopTrainingOnMaxEpisodes`). A finished run (`model.zip`) is reused; an interrupted one
restarts (SB3 runs are short beside the protocol, and this row is a check, not a result). It trains on
one env of the same backend as the other methods (`BatchSingleEnv` for the batch backend).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.atomic import atomic_write, atomic_write_text
from socialdrive.experiments.evaluate import evaluate_policy, summarise
from socialdrive.experiments.run_files import RunFiles
from socialdrive.experiments.runs import EvalSettings
from socialdrive.experiments.train import train_env_seed
from socialdrive.provenance import git_revision

METHOD = "SB3 DQN"


class SB3Policy:
    """Our `act` interface over an SB3 model (flat observations)."""

    def __init__(self, model) -> None:
        self.model = model

    def act(self, obs, deterministic: bool = True):
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        a, _ = self.model.predict(x.reshape(1 if single else x.shape[0], -1),
                                  deterministic=deterministic)
        return int(a[0]) if single else np.asarray(a)


def _make_model(env, hp: Hyperparams, seed: int):
    import torch
    from stable_baselines3 import DQN

    return DQN("MlpPolicy", env, learning_rate=hp.learning_rate, buffer_size=hp.buffer_size,
               learning_starts=hp.learning_starts, batch_size=hp.batch_size, gamma=hp.gamma,
               train_freq=1, gradient_steps=1, target_update_interval=hp.target_update,
               exploration_fraction=1e-9, exploration_initial_eps=hp.epsilon,
               exploration_final_eps=hp.epsilon, max_grad_norm=hp.max_grad_norm,
               policy_kwargs={"net_arch": list(hp.hidden), "activation_fn": torch.nn.ReLU},
               seed=seed, device="cpu", verbose=0)


def _single_env(backend: str, env_config: dict[str, Any]):
    import gymnasium as gym

    from socialdrive.sim.batch.single_env import BatchSingleEnv
    from socialdrive.sim.env import ENV_ID

    if backend == "batch":
        return BatchSingleEnv(env_config)
    if backend == "highway":
        return gym.make(ENV_ID, config=env_config)
    raise ValueError(f"unknown backend {backend!r}; known: batch, highway")


def train_sb3(out: str | Path, seed: int, episodes: int, hp: Hyperparams = TABLE_I,
              env_config: dict[str, Any] | None = None, backend: str = "batch") -> Path:
    """Train (or reuse) SB3's DQN on one env of `backend`; returns the model file."""
    import torch
    from gymnasium.wrappers import FlattenObservation
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    files = RunFiles(out, METHOD, seed)
    model_path = files.dir / "model.zip"
    if model_path.is_file():
        return model_path
    torch.set_num_threads(1)
    env = FlattenObservation(_single_env(backend, dict(env_config or {})))
    env.reset(seed=train_env_seed(seed, 0))
    model = _make_model(env, hp, seed)
    model.learn(total_timesteps=10**9, callback=StopTrainingOnMaxEpisodes(episodes))
    returns = [float(e["r"]) for e in model.ep_info_buffer]  # SB3 keeps the last 100
    atomic_write(model_path, lambda tmp: model.save(tmp))
    atomic_write_text(files.dir / "run.json", json.dumps(
        {"method": METHOD, "seed": seed, "episodes": episodes, "backend": backend,
         "revision": git_revision(),
         "hyperparams": hp.to_dict(), "last_returns": returns,
         "timesteps": int(model.num_timesteps)}, indent=1) + "\n")
    env.close()
    return model_path


def sb3_job(out: str, seed: int, episodes: int, ev: EvalSettings, hp: Hyperparams = TABLE_I,
            env_config: dict[str, Any] | None = None) -> dict[str, Any]:
    """Train then evaluate one SB3 seed (a job for `runs.run_jobs`)."""
    model_path = train_sb3(out, seed, episodes, hp, env_config, ev.backend)
    return {"method": METHOD, "seed": seed, "run_dir": str(model_path.parent),
            "eval": evaluate_sb3(model_path, ev)}


def evaluate_sb3(model_path: Path, ev: EvalSettings) -> dict[str, Any]:
    from stable_baselines3 import DQN

    path = model_path.parent / f"eval_{ev.backend}.json"
    want = {"episodes": ev.episodes, "num_envs": ev.num_envs, "seed": ev.seed,
            "env_config": ev.env_config}
    if path.is_file():
        cached = json.loads(path.read_text())
        if cached.get("settings") == want:
            return cached
    policy = SB3Policy(DQN.load(model_path, device="cpu"))
    rows = evaluate_policy(policy, "DQN", ev.episodes, ev.num_envs, ev.backend, ev.env_config,
                           None, ev.seed)
    result = {"method": METHOD, "settings": want, "summary": summarise(rows),
              "revision": git_revision()}
    atomic_write_text(path, json.dumps(result, indent=1, sort_keys=True) + "\n")
    return result
