"""One job of the protocol: train a (method, seed) and evaluate it; many jobs in parallel.

A job is resumable at both stages: training resumes from its checkpoint, and an evaluation
already written (`RunFiles.eval_file`, atomic) is read instead of rerun when its key (the
policy file's sha256 and the evaluation settings) matches: a retrained policy invalidates its
evaluations by construction. A job
holds its run folder's lock while it trains and evaluates (one writer per run folder), and
Ctrl-C stops every job cleanly (`run_jobs`).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from socialdrive.agents.methods import load_agent
from socialdrive.atomic import atomic_write_text
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, integer
from socialdrive.experiments.evaluate import EVAL_SEED, evaluate_policy, summarise
from socialdrive.experiments.run_files import RunFiles, file_sha256
from socialdrive.experiments.train import (
    Interrupted,
    TrainSettings,
    request_stop,
    stop_requested,
    train,
)
from socialdrive.provenance import git_revision, machine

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


#: seconds the running jobs have to stop cleanly after Ctrl-C before they are terminated
GRACE_S = 20.0
#: the Ctrl-C that terminates the running jobs without waiting (the first asks them to stop)
KILL_AFTER_SIGINTS = 3


def run_jobs(jobs: Sequence[Callable[[], dict[str, Any]]], n_procs: int = 1,
             on_done: Callable[[dict[str, Any]], None] | None = None,
             grace_s: float = GRACE_S) -> list[dict[str, Any]]:
    """Run zero-argument jobs (picklable: `functools.partial` of module functions), `n_procs`
    at a time, each in its own process (1: in this process); results in completion order.

    Ctrl-C (SIGINT, which a terminal sends to every process of the group): no job is started
    any more; the running ones get SIGINT too (a training run stops at its next step and writes
    a checkpoint, an evaluation is abandoned, nothing is half-written) and have `grace_s`
    seconds to end before they are terminated; a second Ctrl-C changes nothing (it says what
    it waits for), a third terminates them at once. Then `Interrupted` is raised. A job that fails stops the others the same way, then its error is
    raised. This process never waits on a lock a dead process may hold (one pipe per job)."""
    check_bounds({"jobs": n_procs}, {"jobs": POSITIVE_INTEGER})
    results: list[dict[str, Any]] = []
    if n_procs == 1:
        for job in jobs:
            r = job()
            results.append(r)
            if on_done:
                on_done(r)
        return results
    return _JobProcesses(list(jobs), n_procs, on_done, grace_s).run()


class _Worker:
    """A job process and its own pipe (no lock shared with other processes)."""

    def __init__(self, ctx) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, args=(child,))
        # SIGINT blocked while the process starts: it inherits the mask, so a Ctrl-C during its
        # start-up waits until its handler is installed (`_worker_main`) instead of killing it
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            self.proc.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        child.close()
        self.job: int | None = None  # the index of the job it runs

    def give(self, i: int, job) -> None:
        self.job = i
        self.conn.send(job)

    def release(self) -> None:
        try:
            self.conn.send(None)  # no more jobs: exit
        except OSError:
            pass


class _JobProcesses:
    def __init__(self, jobs, n_procs: int, on_done, grace_s: float) -> None:
        self.jobs, self.n_procs, self.on_done, self.grace_s = jobs, n_procs, on_done, grace_s
        self.ctx = mp.get_context("spawn")
        self.workers: list[_Worker] = []
        self.results: list[dict[str, Any]] = []
        self.sigints = 0
        self.told = 0  # the Ctrl-Cs already answered
        self.failure: BaseException | None = None
        self.interrupted = False

    def _on_sigint(self, signum: int, frame: Any) -> None:
        self.sigints += 1  # only a flag: no exception inside multiprocessing's code

    def run(self) -> list[dict[str, Any]]:
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, self._on_sigint) if main else None
        try:
            self._loop()
        finally:
            self._close()
            if main:
                signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
        if self.failure is not None:
            raise self.failure
        if self.interrupted or self.sigints:
            raise Interrupted(f"{len(self.results)} of {len(self.jobs)} jobs finished")
        return self.results

    def _stopping(self) -> bool:
        return bool(self.sigints) or self.interrupted or self.failure is not None

    def _busy(self) -> list[_Worker]:
        return [w for w in self.workers if w.job is not None]

    def _loop(self) -> None:
        todo = list(range(len(self.jobs)))
        signalled_at: float | None = None
        while self._busy() or (todo and not self._stopping()):
            while todo and not self._stopping():
                for w in [w for w in self.workers if w.job is None and not w.proc.is_alive()]:
                    self.workers.remove(w)  # an idle process that died (killed from outside)
                    w.conn.close()
                idle = [w for w in self.workers if w.job is None]
                if not idle and len(self.workers) >= self.n_procs:
                    break
                if not idle:
                    self.workers.append(_Worker(self.ctx))
                    idle = self.workers[-1:]
                i = todo.pop(0)
                idle[0].give(i, self.jobs[i])
            busy = self._busy()
            ready = mp_connection.wait([w.conn for w in busy] + [w.proc.sentinel for w in busy],
                                       timeout=0.2)
            for w in busy:
                if w.conn in ready or w.proc.sentinel in ready:
                    self._collect(w)
            busy = self._busy()
            if self._stopping() and busy:
                now = time.monotonic()
                if signalled_at is None:  # a terminal's Ctrl-C reached them; `kill -INT` not
                    signalled_at = now
                    for w in busy:
                        _signal(w.proc, signal.SIGINT)
                    self.told = self.sigints
                elif self.sigints >= KILL_AFTER_SIGINTS or now - signalled_at > self.grace_s:
                    for w in busy:
                        w.proc.terminate()
                elif self.sigints > self.told:  # an impatient Ctrl-C: say what it waits for
                    self.told = self.sigints
                    print(f"stopping: {len(busy)} job(s) are writing their checkpoints; Ctrl-C "
                          f"{KILL_AFTER_SIGINTS - self.sigints} more time(s) to kill them (they "
                          f"then resume from their previous checkpoint)", file=sys.stderr,
                          flush=True)

    def _collect(self, w: _Worker) -> None:
        i, w.job = w.job, None
        try:
            kind, payload = w.conn.recv()
        except (EOFError, OSError):
            kind, payload = "died", None
            self.workers.remove(w)
            w.proc.join()
            w.conn.close()
        if kind == "ok":
            self.results.append(payload)
            if self.on_done and self.failure is None:
                try:
                    self.on_done(payload)
                except Exception as exc:  # noqa: BLE001 - stop the others, then raise it
                    self.failure = exc
        elif kind == "error" and isinstance(payload, KeyboardInterrupt):
            self.interrupted = True
        elif kind == "error":
            self.failure = self.failure or payload
        elif not self._stopping():
            self.failure = ChildProcessError(
                f"job {i + 1} of {len(self.jobs)} ({_describe(self.jobs[i])}) died with exit "
                f"code {w.proc.exitcode}; rerun the same command to resume it")

    def _close(self) -> None:
        for w in self.workers:
            if w.job is None:
                w.release()
            else:  # only after an error in this process
                w.proc.kill()
        deadline = time.monotonic() + 10
        for w in self.workers:
            w.proc.join(max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join()
            w.conn.close()
        self.workers = []


def _describe(job: Any) -> str:
    args = getattr(job, "args", ())
    settings = next((a for a in args if isinstance(a, TrainSettings)), None)
    if settings is not None:
        return f"{settings.method} seed {settings.seed}"
    return getattr(getattr(job, "func", job), "__name__", repr(job))


def _signal(proc, sig: int) -> None:
    try:
        os.kill(proc.pid, sig)
    except (ProcessLookupError, TypeError):
        pass


_IN_JOB = False


def _job_sigint(signum: int, frame: Any) -> None:
    """SIGINT in a job process: the stop flag (a training run polls it); outside training,
    inside the job (an evaluation), stop now."""
    request_stop()
    if _IN_JOB:
        raise Interrupted("stopped")


_job_sigint.stops_training = True  # type: ignore[attr-defined]  (train keeps the flag)


def _worker_main(conn) -> None:
    """A job process: run the jobs the parent sends (None: exit), send back each outcome."""
    signal.signal(signal.SIGINT, _job_sigint)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        conn.send(_run_one(job))


def _run_one(job: Callable[[], dict[str, Any]]) -> tuple[str, Any]:
    global _IN_JOB
    try:
        if stop_requested():
            raise Interrupted("not started")
        _IN_JOB = True
        try:
            return ("ok", job())
        finally:
            _IN_JOB = False
    except BaseException as exc:  # noqa: BLE001 - every outcome goes back to the parent
        _IN_JOB = False
        if not isinstance(exc, ValueError | OSError | KeyboardInterrupt):
            traceback.print_exc()  # a bug: show where, in this process
        try:
            pickle.dumps(exc)
        except Exception:  # noqa: BLE001
            exc = RuntimeError(f"{type(exc).__name__}: {exc}")
        return ("error", exc)
