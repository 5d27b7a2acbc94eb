"""A check on our DQN: Stable-Baselines3's DQN with Table I's hyperparameters, same env.

SB3 is configured to do what ours does: `learning_starts` random transitions, then epsilon
fixed at 0.1 (initial = final = 0.1), one gradient step per transition, target copy every
1000 steps, replay memory 2000, batch 32, gamma 0.9, Adam at 1e-3, a 2 x 256 ReLU MLP,
gradient norm 10, and the same N training envs (`SB3VecEnv` over our vector env;
`gradient_steps=-1` gives one gradient step per transition at any N, and SB3 counts its target
interval in transitions, as we do). One difference cannot be configured: SB3's loss is Huber (smooth L1), ours
the paper's squared error. Training stops after `episodes` episodes (SB3's
`StopTrainingOnMaxEpisodes`). A finished run (`model.zip`) is reused; an interrupted one
restarts (SB3 runs are short beside the protocol, and this row is a check, not a result).
SB3 stops after `ceil(episodes / N)` episodes per env (its callback counts per env); ours stops
at the first `episodes` episodes over all envs.

`SB3Trainer` is its trainer (`trainer.Trainer`, a `check`): the policy file is SB3's
`model.zip`, the policy sees DQN's observation, and a run is finished when its evaluation
belongs to the model on disk. Stable-Baselines3 is imported only when a run is trained or
loaded.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.atomic import atomic_write, atomic_write_text
from socialdrive.provenance import git_revision
from socialdrive.runs.evaluate import EvalSettings
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.job import evaluate_run
from socialdrive.runs.run import Run
from socialdrive.runs.train import Interrupted, stop_requested, train_env_seed
from socialdrive.runs.trainer import RunSpec, Trainer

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
    from stable_baselines3.common.logger import Logger

    model = DQN("MlpPolicy", env, learning_rate=hp.learning_rate, buffer_size=hp.buffer_size,
               learning_starts=hp.learning_starts, batch_size=hp.batch_size, gamma=hp.gamma,
               train_freq=1, gradient_steps=-1, target_update_interval=hp.target_update,
               exploration_fraction=1e-9, exploration_initial_eps=hp.epsilon,
               exploration_final_eps=hp.epsilon, max_grad_norm=hp.max_grad_norm,
               policy_kwargs={"net_arch": list(hp.hidden), "activation_fn": torch.nn.ReLU},
               seed=seed, device="cpu", verbose=0)
    # no logging: SB3's default logger makes a folder /tmp/SB3-<time> at every learn()
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def train_sb3(out: str | Path, seed: int, episodes: int, hp: Hyperparams = TABLE_I,
              env_config: dict[str, Any] | None = None, backend: str = "batch",
              num_envs: int = 8) -> Path:
    """Train (or reuse) SB3's DQN on `num_envs` envs of `backend`; returns the model file.
    Ctrl-C abandons an unfinished SB3 run (nothing is written; it restarts next time)."""
    files = RunFiles(out, METHOD, seed)
    model_path = files.sb3_model
    if model_path.is_file():
        return model_path
    with files.lock():  # one writer per run folder (as `train`)
        if model_path.is_file():
            return model_path
        return _train_sb3_locked(files, model_path, seed, episodes, hp, env_config, backend,
                                 num_envs)


def _train_sb3_locked(files: RunFiles, model_path: Path, seed: int, episodes: int,
                      hp: Hyperparams, env_config: dict[str, Any] | None, backend: str,
                      num_envs: int) -> Path:
    import time

    import torch
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    from socialdrive.agents.methods import get_method
    from socialdrive.runs.envs import make_method_env
    from socialdrive.runs.sb3_vec_env import SB3VecEnv

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    env = SB3VecEnv(make_method_env(get_method("DQN"), num_envs, backend, dict(env_config or {})),
                    seed=train_env_seed(seed, 0))
    model = _make_model(env, hp, seed)
    model.learn(total_timesteps=10**9,
                callback=StopTrainingOnMaxEpisodes(-(-episodes // num_envs)))
    atomic_write(model_path, lambda tmp: model.save(tmp))
    atomic_write_text(files.manifest, json.dumps(
        {"method": METHOD, "seed": seed, "episodes": len(env.returns), "backend": backend,
         "num_envs": num_envs, "revision": git_revision(), "hyperparams": hp.to_dict(),
         "timesteps": int(model.num_timesteps), "wall_s": round(time.perf_counter() - t0, 1),
         "returns": [round(r, 4) for r in env.returns]}, indent=1) + "\n")
    env.close()
    return model_path


def sb3_job(out: str, seed: int, episodes: int, ev: EvalSettings, hp: Hyperparams = TABLE_I,
            env_config: dict[str, Any] | None = None, num_envs: int = 8) -> dict[str, Any]:
    """Train then evaluate one SB3 seed (a job for `executors.run_jobs`)."""
    with RunFiles(out, METHOD, seed).lock():
        model_path = train_sb3(out, seed, episodes, hp, env_config, ev.backend, num_envs)
        if stop_requested():
            raise Interrupted(f"{model_path.parent}: trained, not evaluated")
        return {"method": METHOD, "seed": seed, "run_dir": str(model_path.parent),
                "eval": evaluate_sb3(out, seed, ev)}


def evaluate_sb3(out: str | Path, seed: int, ev: EvalSettings) -> dict[str, Any]:
    """`job.evaluate_run` on the SB3 model (cached beside it), on the DQN's observation."""
    run = SB3.run(out, seed)
    return evaluate_run(run, ev, obs_method=SB3.obs_method,
                        load=partial(SB3.load_policy, run.policy))


class SB3Trainer(Trainer):
    """Stable-Baselines3's DQN as a trainer: a check on our DQN (`model.zip`)."""

    method = METHOD
    check = True

    @property
    def obs_method(self) -> str:
        return "DQN"

    def policy_file(self, files: RunFiles) -> Path:
        return files.sb3_model

    def load_policy(self, path: Path) -> SB3Policy:
        from stable_baselines3 import DQN

        return SB3Policy(DQN.load(path, device="cpu"))

    def is_done(self, run: Run, spec: RunSpec, ev: EvalSettings) -> bool:
        # the model is written once, at the end; its evaluation sees no intention model
        return run.evaluation(ev, None) is not None

    def job(self, spec: RunSpec, runs_dir: str, ev: EvalSettings,
            progress: bool = False) -> Callable[[], dict[str, Any]]:
        return partial(sb3_job, runs_dir, spec.seed, spec.episodes, ev, spec.hp,
                       dict(spec.env_config), spec.num_envs)

    def training_returns(self, run: Run) -> list[float]:
        """SB3's training returns, in the order its episodes ended (run.json's `returns`)."""
        return [float(r) for r in run.files.read_manifest().get("returns", [])]

    def table_note(self, run: Run) -> str:
        m = run.manifest()
        return (f"{METHOD}: Stable-Baselines3's DQN with Table I's hyperparameters on "
                f"the same {m.get('num_envs')} envs of the {m.get('backend')} backend (a "
                f"check on our DQN; its loss is Huber, ours the paper's squared error).")


SB3 = SB3Trainer()
