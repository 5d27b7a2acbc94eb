"""What trains a method's runs, behind one interface: our training loop or another library's.

A `Trainer` is asked, for its method, what a run's policy file is, how to load it, whether a
run is finished (`is_done`: trained as `RunSpec` asks and evaluated under these evaluation
settings), and for the job that trains and evaluates a run (a picklable zero-argument callable
for `executors.run_jobs`). `job.LoopTrainer` is ours (`train.py`'s loop, `policy.pt`);
`sb3_check.SB3Trainer` is Stable-Baselines3's DQN (`model.zip`), a check on ours. `trainers.py`
says which trainer a method has (`trainer_of`).

A trainer that is a `check` (another library's implementation of one of our methods) is kept
out of what is computed over our learners: the training wall-time sums, the highway-env check,
the before-retrain records and the hypotheses' picks; its rows come last in the tables.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.runs.evaluate import EvalSettings
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.run import Run


@dataclass(frozen=True)
class RunSpec:
    """One run as a protocol asks for it: the method, the seed and its training settings
    (each trainer reads those it has: SB3's no checkpoints, no intention model)."""

    method: str
    seed: int
    episodes: int
    num_envs: int = 8
    backend: str = "batch"
    checkpoint_every: int = 250
    env_config: dict[str, Any] = field(default_factory=dict)
    hp: Hyperparams = TABLE_I
    model: str | None = None
    update: str = "torch"  # the gradient update of our DQN family (`TrainSettings.update`)


class Trainer(ABC):
    """The trainer of one method's runs."""

    #: the method whose runs it trains
    method: str
    #: another library's implementation of one of our methods, run as a check on ours
    check: bool = False

    @property
    def obs_method(self) -> str:
        """The method whose observation its policies see (the evaluation's env)."""
        return self.method

    def run(self, runs_dir: str | Path, seed: int) -> Run:
        """The run folder of `seed` under `runs_dir`."""
        files = RunFiles(runs_dir, self.method, seed)
        return Run(files, self.method, seed, self.policy_file(files))

    def policy_file(self, files: RunFiles) -> Path:
        """The policy file of a run folder (its evaluations' key)."""
        return files.policy

    @abstractmethod
    def load_policy(self, path: Path) -> Any:
        """The policy in `path` (anything with `act(obs, deterministic=True)`)."""

    @abstractmethod
    def is_done(self, run: Run, spec: RunSpec, ev: EvalSettings) -> bool:
        """Whether `run` is trained as `spec` asks and evaluated under `ev` (its evaluation is
        that of the policy file on disk): its job would only read."""

    @abstractmethod
    def job(self, spec: RunSpec, runs_dir: str, ev: EvalSettings,
            progress: bool = False) -> Callable[[], dict[str, Any]]:
        """The job that trains (or resumes) then evaluates `spec`'s run under `runs_dir`: a
        picklable zero-argument callable returning {"method", "seed", "run_dir", "eval"}."""

    #: whether `group_job` trains several seeds in one process (our training loop)
    groups: bool = False

    def group_job(self, specs: list[RunSpec], runs_dir: str, ev: EvalSettings,
                  progress: bool = False) -> Callable[[], dict[str, Any]]:
        """The job that trains the seeds of `specs` (one method, settings that differ by the
        seed only) as one group, then evaluates each: {"runs": [each run's `job` result]}.
        Trainers without groups (`groups` False) do not have it."""
        raise NotImplementedError(f"{self.method}: its trainer trains one seed per job")

    def table_note(self, run: Run) -> str | None:
        """What the tables say about this method's rows (`run`: its first seed), or None."""
        return None

    def training_returns(self, run: Run) -> list[float]:
        """The training return of each episode of `run`, in order (the reward curves): its
        episode log."""
        return [float(r["return"]) for r in run.files.read_episodes()]
