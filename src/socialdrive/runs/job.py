"""One job of the protocol: train a (method, seed) and evaluate it (many jobs at once:
`executors.run_jobs`), and `LoopTrainer`, the trainer of our methods (`trainer.Trainer`).

A job is resumable at both stages: training resumes from its checkpoint, and an evaluation
already written (`RunFiles.eval_file`, atomic) is read instead of rerun when its key (the
policy file's sha256 and the evaluation settings, `run.eval_key`) matches: a retrained policy
invalidates its evaluations by construction. A job holds its run folder's lock while it trains
and evaluates (one writer per run folder), and Ctrl-C stops every job cleanly
(`executors.run_jobs`); a job run again after its process died resumes from its checkpoint.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from socialdrive.agents.methods import get_method, load_agent
from socialdrive.atomic import atomic_write_text
from socialdrive.provenance import git_revision, machine
from socialdrive.runs.evaluate import EVAL_BOUNDS, EvalSettings, evaluate_policy, summarise
from socialdrive.runs.folder import file_sha256
from socialdrive.runs.run import Run, eval_key
from socialdrive.runs.train import Interrupted, TrainSettings, stop_requested, train, train_group
from socialdrive.runs.trainer import RunSpec, Trainer

__all__ = ["EVAL_BOUNDS", "EvalSettings", "LoopTrainer", "evaluate_run", "run_group_job",
           "run_job"]


def evaluate_run(run: Run, ev: EvalSettings, model: str | None = None, progress: bool = False,
                 load: Callable[[], Any] | None = None,
                 obs_method: str | None = None) -> dict[str, Any]:
    """Evaluate the run's policy file (`run.policy`), cached in eval_<backend>.json under the
    key (the policy file's sha256, the settings).

    `load` returns the policy (anything with `act`; default: `load_agent(run.policy)`), and
    `obs_method` names the method whose observation it sees (default: `run.method`)."""
    cached = run.evaluation(ev, model)
    if cached is not None:
        return cached
    files, policy = run.files, run.policy
    with files.lock():  # the run folder's one writer (a training run holds it too)
        cached = run.evaluation(ev, model)
        if cached is not None:
            return cached
        if not policy.is_file():
            raise ValueError(f"{files.dir}: no policy file {policy.name} to evaluate")
        key = eval_key(ev, model, file_sha256(policy))
        agent = load() if load is not None else load_agent(policy)
        rows = evaluate_policy(agent, obs_method or run.method, ev.episodes, ev.num_envs,
                               ev.backend, ev.env_config, model, ev.seed, progress)
        result = {"method": run.method, "settings": key,
                  "summary": summarise(rows), "revision": git_revision(), "machine": machine(),
                  "by_intention": {lab: summarise([r for r in rows if r["tv_intention"] == lab])
                                   for lab in ("yielding", "passing")
                                   if any(r["tv_intention"] == lab for r in rows)}}
        atomic_write_text(files.eval_file(ev.backend),
                          json.dumps(result, indent=1, sort_keys=True) + "\n")
    return result


def run_job(settings: TrainSettings, out: str, ev: EvalSettings | None,
            progress: bool = False) -> dict[str, Any]:
    """Train (or resume) then evaluate one (method, seed); returns the evaluation summary.

    A finished run whose policy file is gone is trained again (`train`), so that every
    evaluation in a table belongs to a policy on disk; `result["retrain"]` then compares the new
    evaluation with the one it replaced (`Run.retrain_comparison`)."""
    run = LoopTrainer(settings.method).run(out, settings.seed)
    with run.files.lock():  # one writer: train, evaluate
        files = train(settings, out, resume=True, progress=progress).files
        if stop_requested():  # SIGINT during the run's last writes: do not start evaluating
            raise Interrupted(f"{files.dir}: trained, not evaluated")
        return _evaluated(run, settings, ev, progress)


def _evaluated(run: Run, settings: TrainSettings, ev: EvalSettings | None,
               progress: bool) -> dict[str, Any]:
    result = {"method": settings.method, "seed": settings.seed, "run_dir": str(run.dir)}
    if ev is not None:
        result["eval"] = evaluate_run(run, ev, settings.model, progress)
        result["retrain"] = run.retrain_comparison(ev.backend)
    return result


def run_group_job(group: list[TrainSettings], out: str, ev: EvalSettings | None,
                  progress: bool = False) -> dict[str, Any]:
    """`run_job` for the seeds of one group: train (or resume) them together
    (`train.train_group`: each seed's run folder as alone), then evaluate each;
    {"runs": [each seed's `run_job` result]}."""
    runs = [LoopTrainer(s.method).run(out, s.seed) for s in group]
    train_group(group, out, resume=True, progress=progress)
    if stop_requested():
        raise Interrupted(f"{runs[0].dir} and its group: trained, not evaluated")
    out_runs = []
    for run, s in zip(runs, group, strict=True):
        with run.files.lock():
            out_runs.append(_evaluated(run, s, ev, progress))
    return {"runs": out_runs}


class LoopTrainer(Trainer):
    """Our methods' trainer: `train.py`'s loop (resumable from its checkpoints), `policy.pt`."""

    def __init__(self, method: str) -> None:
        self.method = get_method(method).name

    groups = True

    def train_settings(self, spec: RunSpec) -> TrainSettings:
        return TrainSettings(spec.method, seed=spec.seed, episodes=spec.episodes,
                             num_envs=spec.num_envs, backend=spec.backend,
                             checkpoint_every=spec.checkpoint_every,
                             env_config=dict(spec.env_config), hp=spec.hp, model=spec.model,
                             update=spec.update)

    def load_policy(self, path: Path) -> Any:
        return load_agent(path)

    def is_done(self, run: Run, spec: RunSpec, ev: EvalSettings) -> bool:
        return (run.is_trained(self.train_settings(spec).to_dict(), spec.episodes)
                and run.evaluation(ev, spec.model) is not None)

    def job(self, spec: RunSpec, runs_dir: str, ev: EvalSettings,
            progress: bool = False) -> Callable[[], dict[str, Any]]:
        return partial(run_job, self.train_settings(spec), runs_dir, ev, progress)

    def group_job(self, specs: list[RunSpec], runs_dir: str, ev: EvalSettings,
                  progress: bool = False) -> Callable[[], dict[str, Any]]:
        return partial(run_group_job, [self.train_settings(s) for s in specs], runs_dir, ev,
                       progress)
