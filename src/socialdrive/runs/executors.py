"""Many jobs at once: the process executor (spawned processes on this machine) and the Ray
executor (Ray tasks, on a local Ray or a cluster); `run_jobs` runs a list of jobs on either.

A job is a zero-argument callable (picklable: a `functools.partial` of a module function,
e.g. `job.run_job`); what it does, and that it resumes from its checkpoint when run again,
is the job's business (`runs`). The executors share the contract: results in job order,
`on_done` per job as it finishes, a failing job's error raised after the others were stopped,
Ctrl-C leaving every run resumable (`lifecycle.Interrupted`), and the job side (`_run_one`: the
outcome of a job as ("ok", result) or ("error", exception), SIGINT as the stop flag).
The Ray executor adds: a task whose worker dies (killed, out of memory, its node lost) is run
again by Ray and resumes from its checkpoint (docs/runs.md, "Executors: processes and Ray").
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import pickle
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.runs.lifecycle import (
    Interrupted,
    clear_stop,
    request_stop,
    stop_requested,
)

#: the executors `run_jobs` knows (`socialdrive reproduce --executor`)
EXECUTORS = ("process", "ray")
#: how a missing Ray is installed (the project's dependencies hold it: `make install`)
RAY_INSTALL = "pip install 'ray>=2.40,<3' (or `make install`, which installs the project's " \
              "dependencies)"
#: how often Ray runs a task again whose worker died (a job that raises is never run again)
RAY_MAX_RETRIES = 3
#: the local Ray's object store (the jobs' arguments and results are small dicts)
RAY_OBJECT_STORE_BYTES = 100 * 1024**2
#: seconds the running jobs have to stop cleanly after Ctrl-C before they are terminated
GRACE_S = 20.0
#: the Ctrl-C that terminates the running jobs without waiting (the first asks them to stop)
KILL_AFTER_SIGINTS = 3
#: seconds a `host:port` address has to accept a connection, then to answer as a Ray head
RAY_PROBE_S = 5.0
#: the call of Ray's GCS (its gRPC service) that tells a Ray head: it takes an empty request
#: and needs no cluster state (`ray.init` makes it first, to learn the cluster's id)
RAY_PROBE_METHOD = "/ray.rpc.NodeInfoGcsService/GetClusterId"


def check_executor(executor: str, address: str | None = None) -> None:
    """A ValueError for an unknown executor, an address without Ray, Ray not importable, or a
    `host:port` address where nothing answers."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}: use one of {', '.join(EXECUTORS)}")
    if address and executor != "ray":
        raise ValueError(f"--address {address}: only with --executor ray (the process "
                         f"executor runs on this machine)")
    if executor == "ray":
        import_ray()
        if address:
            _check_reachable(address)


def import_ray():
    """The `ray` module, or a ValueError naming the install command."""
    try:
        import ray
    except ImportError as exc:
        raise ValueError(f"--executor ray: Ray is not installed ({exc}); install it with "
                         f"{RAY_INSTALL}") from exc
    return ray


def run_jobs(jobs: Sequence[Callable[[], dict[str, Any]]], n_procs: int = 1,
             on_done: Callable[[dict[str, Any]], None] | None = None,
             grace_s: float = GRACE_S, executor: str = "process",
             address: str | None = None) -> list[dict[str, Any]]:
    """Run zero-argument jobs (picklable: `functools.partial` of module functions); results in
    job order, `on_done(result)` as each finishes.

    `executor="process"`: `n_procs` at a time, each in its own process (1: in this process).
    `executor="ray"`: each job a Ray task on the Ray at `address` (None: a local Ray of
    `n_procs` CPUs, started and shut down here; a Ray this process is connected to already is
    used as it is); a task whose worker dies is run again, up to `RAY_MAX_RETRIES` times.

    Ctrl-C (SIGINT): no job is started any more; the running ones are asked to stop (a training
    run stops at its next step and writes a checkpoint, an evaluation is abandoned, nothing is
    half-written) and have `grace_s` seconds to end before they are terminated; a second Ctrl-C
    changes nothing (it says what it waits for), a third terminates them at once. Then
    `Interrupted` is raised. A job that fails stops the others the same way, then its error is
    raised. This process never waits on a lock a dead process may hold."""
    check_bounds({"jobs": n_procs}, {"jobs": POSITIVE_INTEGER})
    check_executor(executor, address)
    if executor == "ray":
        return _RayJobs(list(jobs), n_procs, on_done, grace_s, address).run()
    results: list[dict[str, Any]] = []
    if n_procs == 1:
        for job in jobs:
            r = job()
            results.append(r)
            if on_done:
                on_done(r)
        return results
    return _JobProcesses(list(jobs), n_procs, on_done, grace_s).run()


class _Jobs:
    """What both executors do in this process: Ctrl-C as a counter, the jobs' outcomes (the
    results by job, `on_done`, the first failure), and the stop sequence's messages."""

    def __init__(self, jobs, on_done, grace_s: float) -> None:
        self.jobs, self.on_done, self.grace_s = jobs, on_done, grace_s
        self.results: dict[int, dict[str, Any]] = {}
        self.sigints = 0
        self.told = 0  # the Ctrl-Cs already answered
        self.failure: BaseException | None = None
        self.interrupted = False

    def _on_sigint(self, signum: int, frame: Any) -> None:
        self.sigints += 1  # only a flag: no exception inside multiprocessing's or Ray's code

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
        return [self.results[i] for i in sorted(self.results)]

    def _loop(self) -> None:
        raise NotImplementedError

    def _close(self) -> None:
        raise NotImplementedError

    def _stopping(self) -> bool:
        return bool(self.sigints) or self.interrupted or self.failure is not None

    def _outcome(self, i: int, kind: str, payload: Any, died: str = "") -> None:
        """Job `i` ended: "ok" (its result), "error" (its exception) or "died" (how)."""
        if kind == "ok":
            self.results[i] = payload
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
                f"job {i + 1} of {len(self.jobs)} ({_describe(self.jobs[i])}) {died}; rerun "
                f"the same command to resume it")

    def _say_waiting(self, running: int) -> None:
        """An impatient Ctrl-C: say what it waits for."""
        if self.sigints > self.told:
            self.told = self.sigints
            print(f"stopping: {running} job(s) are writing their checkpoints; Ctrl-C "
                  f"{KILL_AFTER_SIGINTS - self.sigints} more time(s) to kill them (they "
                  f"then resume from their previous checkpoint)", file=sys.stderr, flush=True)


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


class _JobProcesses(_Jobs):
    """The process executor: spawned processes, each with its own pipe."""

    def __init__(self, jobs, n_procs: int, on_done, grace_s: float) -> None:
        super().__init__(jobs, on_done, grace_s)
        self.n_procs = n_procs
        self.ctx = mp.get_context("spawn")
        self.workers: list[_Worker] = []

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
                else:
                    self._say_waiting(len(busy))

    def _collect(self, w: _Worker) -> None:
        i, w.job = w.job, None
        try:
            kind, payload = w.conn.recv()
        except (EOFError, OSError):
            kind, payload = "died", None
            self.workers.remove(w)
            w.proc.join()
            w.conn.close()
        self._outcome(i, kind, payload, f"died with exit code {w.proc.exitcode}")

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


class _RayJobs(_Jobs):
    """The Ray executor: every job a Ray task of one CPU, all submitted at once (Ray runs as
    many as the cluster has CPUs; a local Ray gets `n_procs`). A task whose worker process
    dies is run again by Ray (`max_retries`); a job that raises is not (its outcome comes
    back as a value, as from a job process). Ctrl-C: `ray.cancel` of every unfinished task
    (the queued ones never start; in a running one it is a SIGINT, which sets the stop flag:
    a training run writes its checkpoint and stops), then `ray.cancel(force=True)` (the
    worker is killed: the run resumes from its previous checkpoint) after `grace_s` or a
    third Ctrl-C. A Ctrl-C while Ray starts stops the start there (nothing was submitted)."""

    def __init__(self, jobs, n_procs: int, on_done, grace_s: float,
                 address: str | None) -> None:
        super().__init__(jobs, on_done, grace_s)
        self.n_procs, self.address = n_procs, address
        self.ray = import_ray()
        self.started = False  # whether this call started Ray (then it shuts it down)
        self.starting = False  # Ray's start under way: a Ctrl-C stops it there

    def _on_sigint(self, signum: int, frame: Any) -> None:
        super()._on_sigint(signum, frame)
        if self.starting:  # in `ray.init` (nothing submitted yet): stop it now
            self.starting = False
            raise KeyboardInterrupt

    def _loop(self) -> None:
        ray = self.ray
        self.started = not ray.is_initialized()  # set first: `_close` shuts a half-started Ray
        self.starting = True
        try:
            _start_ray(ray, self.address, self.n_procs)
            self.starting = False
        except KeyboardInterrupt:  # Ctrl-C during the start: no job ran, none is to stop
            self.starting = False
            self.interrupted = True
            return
        task = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES,
                          retry_exceptions=False)(_ray_task)
        pending = {task.remote(job): i for i, job in enumerate(self.jobs)}
        cancelled_at: float | None = None
        forced_at: float | None = None
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.2)
            for ref in ready:
                self._collect(pending.pop(ref), ref)
            if not (self._stopping() and pending):
                continue
            now = time.monotonic()
            if cancelled_at is None:
                cancelled_at = now
                for ref in pending:
                    ray.cancel(ref)
                self.told = self.sigints
            elif forced_at is None and (self.sigints >= KILL_AFTER_SIGINTS
                                        or now - cancelled_at > self.grace_s):
                forced_at = now
                for ref in pending:
                    ray.cancel(ref, force=True)
            elif forced_at is not None and now - forced_at > 10:
                break  # killed workers that Ray does not report: do not wait for them
            elif forced_at is None:
                self._say_waiting(len(pending))

    def _collect(self, i: int, ref) -> None:
        exceptions = self.ray.exceptions
        try:
            kind, payload = self.ray.get(ref)
        except exceptions.TaskCancelledError:
            kind, payload = "error", Interrupted("cancelled")
        except exceptions.RayTaskError as exc:  # before the job ran, e.g. its module not found
            kind, payload = "error", RuntimeError(
                f"job {i + 1} of {len(self.jobs)} ({_describe(self.jobs[i])}) failed in its Ray "
                f"worker ({type(exc.cause).__name__}: {exc.cause}); is the project installed "
                f"on every node of the cluster?")
        except exceptions.RayError as exc:  # its worker died on every try (or its node)
            self._outcome(i, "died", None, f"died {RAY_MAX_RETRIES + 1} times (Ray ran it "
                                           f"again {RAY_MAX_RETRIES} times; "
                                           f"{type(exc).__name__}: {_first_line(exc)})")
            return
        self._outcome(i, kind, payload)

    def _close(self) -> None:
        if self.started:
            self.ray.shutdown()  # also a Ray whose start a Ctrl-C stopped half-way


def _start_ray(ray, address: str | None, n_procs: int) -> bool:
    """Connect to the Ray at `address`, or start a local one of `n_procs` CPUs (`"local"`: not
    a cluster that `ray start` or RAY_ADDRESS left around); a Ray this process is connected to
    already is used. Whether this call started it."""
    if ray.is_initialized():
        return False
    quiet = {"include_dashboard": False, "logging_level": logging.ERROR, "log_to_driver": True}
    try:
        if address:
            ray.init(address=address, **quiet)
        else:
            ray.init(address="local", num_cpus=n_procs,
                     object_store_memory=RAY_OBJECT_STORE_BYTES, **quiet)
    except ConnectionError as exc:
        raise ValueError(f"--address {address}: cannot connect to Ray ({exc})") from exc
    return True


def _check_reachable(address: str, timeout_s: float | None = None) -> None:
    """A `host:port` address is refused now, within about 2 x `timeout_s` (None:
    `RAY_PROBE_S`), unless a Ray head answers there: where no server listens, or a server that
    is not Ray's GCS, `ray.init` would retry for many minutes, deaf to Ctrl-C. A TCP connect,
    then one gRPC call of the GCS (`RAY_PROBE_METHOD`), each bounded by `timeout_s`; an answer,
    or a refusal for want of Ray's authentication token (which `ray.init` brings), is a Ray.
    `auto` and `ray://...` are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or "/" in address:
        return
    timeout_s = RAY_PROBE_S if timeout_s is None else timeout_s
    hint = "start one with `ray start --head` and give the address it prints"
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ValueError(f"--address {address}: no Ray there ({exc}); {hint}") from exc
    why = _not_ray(address, timeout_s)
    if why is not None:
        raise ValueError(f"--address {address}: a server listens there but it is not a Ray head "
                         f"({why}); {hint}")


def _not_ray(address: str, timeout_s: float) -> str | None:
    """None if Ray's GCS answers `RAY_PROBE_METHOD` at `address` within `timeout_s`, else
    what happened instead. The call runs in a daemon thread and this thread waits for it in
    Python, so a Ctrl-C always stops the wait: in the calling thread a gRPC call can sit in C
    (its channel's close, its connect) past a Ctrl-C until its deadline (seen on a loaded
    machine); the abandoned call ends at its deadline."""
    found: dict[str, str | None] = {}
    probe = threading.Thread(target=_probe_ray, args=(address, timeout_s, found), daemon=True,
                             name="ray-address-probe")
    probe.start()
    while probe.is_alive():
        probe.join(0.1)
    return found.get("why", "the probe ended without an answer")


def _probe_ray(address: str, timeout_s: float, found: dict[str, str | None]) -> None:
    import grpc  # Ray's own dependency: its GCS is a gRPC server

    channel = grpc.insecure_channel(address)
    try:  # the request has no fields: empty bytes; the reply is not decoded
        channel.unary_unary(RAY_PROBE_METHOD)(b"", timeout=timeout_s)
        found["why"] = None
    except grpc.RpcError as exc:
        code = exc.code()
        if code in (grpc.StatusCode.UNAUTHENTICATED, grpc.StatusCode.PERMISSION_DENIED):
            found["why"] = None  # the GCS refuses a caller without the cluster's token: a Ray
        elif code == grpc.StatusCode.DEADLINE_EXCEEDED:
            found["why"] = f"no answer to Ray's protocol within {timeout_s:g} s"
        else:
            found["why"] = f"it does not answer Ray's protocol: {code.name}: {exc.details()}"
    except Exception as exc:  # noqa: BLE001  (reported in the refusal, not raised in a thread)
        found["why"] = f"the probe failed: {exc}"
    finally:
        channel.close()


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else ""


def _ray_task(job: Callable[[], dict[str, Any]]) -> tuple[str, Any]:
    """A job in a Ray worker, which runs task after task: the stop flag and the SIGINT handler
    (`ray.cancel` raises SIGINT in the task: the stop flag, as in a job process) are this
    task's."""
    clear_stop()
    previous = signal.signal(signal.SIGINT, _job_sigint)
    try:
        return _run_one(job)
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)


def _describe(job: Any) -> str:
    # imported here, not at the top: job processes and Ray workers import this module before
    # their job (a bare job stays a bare interpreter); only the parent describes a failed job
    from socialdrive.runs.train import TrainSettings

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
