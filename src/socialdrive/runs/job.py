"""One job of the protocol: train a (method, seed) and evaluate it (many jobs at once:
`executors.run_jobs`).

A job is resumable at both stages: training resumes from its checkpoint, and an evaluation
already written (`RunFiles.eval_file`, atomic) is read instead of rerun when its key (the
policy file's sha256 and the evaluation settings) matches: a retrained policy invalidates its
evaluations by construction. A job
holds its run folder's lock while it trains and evaluates (one writer per run folder), and
Ctrl-C stops every job cleanly (`executors.run_jobs`); a job run again after its process died
resumes from its checkpoint.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from socialdrive.agents.methods import load_agent
from socialdrive.atomic import atomic_write_text
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, integer
from socialdrive.provenance import git_revision, machine
from socialdrive.runs.evaluate import EVAL_SEED, evaluate_policy, summarise
from socialdrive.runs.folder import RunFiles, file_sha256
from socialdrive.runs.train import Interrupted, TrainSettings, stop_requested, train

#: EvalSettings' declared bounds (`socialdrive.bounds`)
EVAL_BOUNDS = {"episodes": POSITIVE_INTEGER, "num_envs": POSITIVE_INTEGER, "seed": integer(0)}


@dataclass
class EvalSettings:
    episodes: int = 5000
    num_envs: int = 100
    backend: str = "batch"
    seed: int = EVAL_SEED
    env_config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_bounds(self, EVAL_BOUNDS)


def _eval_key(ev: EvalSettings, model: str | None, policy_sha256: str) -> dict[str, Any]:
    """The evaluation cache's key: the policy file's sha256 and the evaluation settings."""
    return {"episodes": ev.episodes, "num_envs": ev.num_envs, "seed": ev.seed,
            "env_config": ev.env_config, "model": model, "policy_sha256": policy_sha256}


def read_evaluation(path: Path) -> dict[str, Any] | None:
    """An evaluation file as written by `evaluate_run`, or None when there is none."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}); delete it to "
                         f"re-evaluate") from exc


def cached_evaluation(files: RunFiles, ev: EvalSettings, model: str | None = None,
                      policy: Path | None = None) -> dict[str, Any] | None:
    """The evaluation written beside the run for this policy file (`policy`, default
    `files.policy`; by its sha256) and these settings, or None (an evaluation of another
    policy file, e.g. before a retrain, is stale)."""
    policy = files.policy if policy is None else policy
    cached = read_evaluation(files.eval_file(ev.backend))
    if cached is None or not policy.is_file():
        return None
    return cached if cached.get("settings") == _eval_key(ev, model, file_sha256(policy)) else None


def evaluate_run(files: RunFiles, method: str, ev: EvalSettings, model: str | None = None,
                 progress: bool = False, load: Callable[[], Any] | None = None,
                 obs_method: str | None = None, policy: Path | None = None) -> dict[str, Any]:
    """Evaluate the run's policy file (`policy`, default `files.policy`), cached in
    eval_<backend>.json under the key (the policy file's sha256, the settings).

    `load` returns the policy (anything with `act`; default: `load_agent(policy)`), and
    `obs_method` names the method whose observation it sees (default: `method`)."""
    policy = files.policy if policy is None else policy
    cached = cached_evaluation(files, ev, model, policy)
    if cached is not None:
        return cached
    with files.lock():  # the run folder's one writer (a training run holds it too)
        cached = cached_evaluation(files, ev, model, policy)
        if cached is not None:
            return cached
        if not policy.is_file():
            raise ValueError(f"{files.dir}: no policy file {policy.name} to evaluate")
        key = _eval_key(ev, model, file_sha256(policy))
        agent = load() if load is not None else load_agent(policy)
        rows = evaluate_policy(agent, obs_method or method, ev.episodes, ev.num_envs,
                               ev.backend, ev.env_config, model, ev.seed, progress)
        result = {"method": method, "settings": key,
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
    evaluation with the one it replaced (see `retrain_comparison`)."""
    with RunFiles(out, settings.method, settings.seed).lock():  # one writer: train, evaluate
        files = train(settings, out, resume=True, progress=progress)
        if stop_requested():  # SIGINT during the run's last writes: do not start evaluating
            raise Interrupted(f"{files.dir}: trained, not evaluated")
        result = {"method": settings.method, "seed": settings.seed, "run_dir": str(files.dir)}
        if ev is not None:
            result["eval"] = evaluate_run(files, settings.method, ev, settings.model, progress)
            result["retrain"] = retrain_comparison(files, settings.method, settings.seed,
                                                   ev.backend)
    return result


RETRAIN_KEYS = ("collision_rate", "success_rate", "avg_reward", "avg_speed")


def retrain_comparison(files: RunFiles, method: str, seed: int,
                       backend: str) -> dict[str, Any] | None:
    """When the run was trained again, its evaluation before (`RunFiles.before_retrain_file`)
    and now, under the same settings (the policy files differ or not); None otherwise."""
    old = read_evaluation(files.before_retrain_file(backend))
    new = read_evaluation(files.eval_file(backend))
    if old is None or new is None or _settings_only(old) != _settings_only(new):
        return None
    before = {k: old["summary"][k] for k in RETRAIN_KEYS}
    after = {k: new["summary"][k] for k in RETRAIN_KEYS}
    return {"method": method, "seed": seed, "identical": before == after,
            "before": before, "after": after}


def _settings_only(evaluation: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in evaluation.get("settings", {}).items() if k != "policy_sha256"}
