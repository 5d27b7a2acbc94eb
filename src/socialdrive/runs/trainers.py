"""Which trainer a method has (`trainer.Trainer`): SB3's DQN check, or our training loop.

`trainer_of(method)` is how the tables, `reproduce` and the benchmarks ask about a method
(its policy file, whether a run is finished, its job, whether it is a check) instead of testing
its name; `open_run` is a run folder read through its trainer's policy file.
"""

from __future__ import annotations

from pathlib import Path

from socialdrive.runs.job import LoopTrainer
from socialdrive.runs.run import Run
from socialdrive.runs.sb3_check import SB3
from socialdrive.runs.trainer import Trainer

#: the checks on our learners (another library's implementations), in the tables' order
CHECKS: tuple[Trainer, ...] = (SB3,)


def trainer_of(method: str) -> Trainer:
    """The trainer of `method`; ValueError for an unknown method."""
    for check in CHECKS:
        if check.method == method:
            return check
    return LoopTrainer(method)


def check_methods() -> tuple[str, ...]:
    """The methods that are checks on ours (`Trainer.check`), in order."""
    return tuple(t.method for t in CHECKS)


def is_check(method: str) -> bool:
    """Whether `method` is a check on our learners (its trainer's `check`)."""
    return trainer_of(method).check


def open_run(runs_dir: str | Path, method: str, seed: int) -> Run:
    """The run folder of (method, seed) under `runs_dir`, read through its trainer."""
    return trainer_of(method).run(runs_dir, seed)
