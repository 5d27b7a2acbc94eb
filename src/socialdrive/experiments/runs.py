"""One job of the protocol: train a (method, seed) and evaluate it; many jobs in parallel.

A job is resumable at both stages: training resumes from its checkpoint, and an evaluation
already written (`eval_<backend>.json` beside the run, atomic) is read instead of rerun.
"""

from __future__ import annotations

import json
import multiprocessing as mp
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from socialdrive.agents.methods import load_agent
from socialdrive.atomic import atomic_write_text
from socialdrive.experiments.evaluate import EVAL_SEED, evaluate_policy, summarise
from socialdrive.experiments.run_files import RunFiles
from socialdrive.experiments.train import TrainSettings, train
from socialdrive.provenance import git_revision, machine


@dataclass
class EvalSettings:
    episodes: int = 5000
    num_envs: int = 100
    backend: str = "batch"
    seed: int = EVAL_SEED
    env_config: dict[str, Any] = field(default_factory=dict)


def eval_path(files: RunFiles, backend: str) -> Path:
    return files.dir / f"eval_{backend}.json"


def _eval_key(ev: EvalSettings, model: str | None) -> dict[str, Any]:
    return {"episodes": ev.episodes, "num_envs": ev.num_envs, "seed": ev.seed,
            "env_config": ev.env_config, "model": model}


def cached_evaluation(files: RunFiles, ev: EvalSettings,
                      model: str | None = None) -> dict[str, Any] | None:
    """The evaluation written beside the run with these settings, or None."""
    path = eval_path(files, ev.backend)
    if not path.is_file():
        return None
    try:
        cached = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}); delete it to "
                         f"re-evaluate") from exc
    return cached if cached.get("settings") == _eval_key(ev, model) else None


def evaluate_run(files: RunFiles, method: str, ev: EvalSettings, model: str | None = None,
                 progress: bool = False, load: Callable[[], Any] | None = None,
                 obs_method: str | None = None) -> dict[str, Any]:
    """Evaluate the run's final policy (cached in eval_<backend>.json when the settings match).

    `load` returns the policy (anything with `act`; default: `load_agent(files.policy)`), and
    `obs_method` names the method whose observation it sees (default: `method`)."""
    cached = cached_evaluation(files, ev, model)
    if cached is not None:
        return cached
    agent = load() if load is not None else load_agent(files.policy)
    rows = evaluate_policy(agent, obs_method or method, ev.episodes, ev.num_envs, ev.backend,
                           ev.env_config, model, ev.seed, progress)
    result = {"method": method, "settings": _eval_key(ev, model), "summary": summarise(rows),
              "revision": git_revision(), "machine": machine(),
              "by_intention": {lab: summarise([r for r in rows if r["tv_intention"] == lab])
                               for lab in ("yielding", "passing")
                               if any(r["tv_intention"] == lab for r in rows)}}
    atomic_write_text(eval_path(files, ev.backend), json.dumps(result, indent=1, sort_keys=True)
                      + "\n")
    return result


def run_job(settings: TrainSettings, out: str, ev: EvalSettings | None,
            progress: bool = False) -> dict[str, Any]:
    """Train (or resume) then evaluate one (method, seed); returns the evaluation summary.

    A finished run whose policy file is gone is trained again (`train`), so that every
    evaluation in a table belongs to a policy on disk; `result["retrain"]` then compares the new
    evaluation with the one it replaced (see `retrain_comparison`)."""
    files = train(settings, out, resume=True, progress=progress)
    result = {"method": settings.method, "seed": settings.seed, "run_dir": str(files.dir)}
    if ev is not None:
        result["eval"] = evaluate_run(files, settings.method, ev, settings.model, progress)
        result["retrain"] = retrain_comparison(files, settings.method, settings.seed, ev.backend)
    return result


RETRAIN_KEYS = ("collision_rate", "success_rate", "avg_reward", "avg_speed")


def retrain_comparison(files: RunFiles, method: str, seed: int,
                       backend: str) -> dict[str, Any] | None:
    """When the run was trained again, its evaluation before (`eval_<backend>.before-retrain.json`)
    and now; None otherwise."""
    path = eval_path(files, backend)
    old_path = path.with_name(path.stem + ".before-retrain.json")
    if not (old_path.is_file() and path.is_file()):
        return None
    old = json.loads(old_path.read_text())
    new = json.loads(path.read_text())
    if old.get("settings") != new.get("settings"):
        return None
    before = {k: old["summary"][k] for k in RETRAIN_KEYS}
    after = {k: new["summary"][k] for k in RETRAIN_KEYS}
    return {"method": method, "seed": seed, "identical": before == after,
            "before": before, "after": after}


def run_jobs(jobs: Sequence[Callable[[], dict[str, Any]]], n_procs: int = 1,
             on_done: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run zero-argument jobs (picklable: `functools.partial` of module functions), `n_procs`
    at a time in separate processes (1: in this process)."""
    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or n_procs < 1:
        raise ValueError(f"jobs must be a positive integer, got {n_procs!r}")
    results: list[dict[str, Any]] = []
    if n_procs == 1:
        for job in jobs:
            r = job()
            results.append(r)
            if on_done:
                on_done(r)
        return results
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n_procs, mp_context=ctx) as pool:
        futures = [pool.submit(job) for job in jobs]
        for fut in as_completed(futures):
            r = fut.result()
            results.append(r)
            if on_done:
                on_done(r)
    return results
