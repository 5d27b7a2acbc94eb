"""A training run's life around its loop (`train.py`): Ctrl-C, the resume rules, the retrain.

Ctrl-C (SIGINT) stops a run cleanly: within `sigint_stops_training` SIGINT only sets a stop
flag, which the loop reads at every vector step (no exception in the middle of an update or a
file write); the loop then writes the log and a checkpoint of the episodes finished so far,
`run.json` says "stopped", and `Interrupted` (a KeyboardInterrupt) is raised. In a job process
(`executors.run_jobs`) the flag is the process's: a SIGINT received before training began
stops it too.

Resuming: `refuse_resume_without_run` (the CLI's `--resume` continues a run, it does not start
one), `check_same_run` (a resumed run is the same experiment: `run.settings_differ`), and
`finished_before` (a finished run is reused when its policy file loads and is one of its
method; otherwise it is trained again from its seed, `retrain`). The run folder's lock
(`RunFiles.lock`) is held by `train` around all of it.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from socialdrive.agents.methods import Method, check_policy_method, load_agent
from socialdrive.atomic import atomic_write_text
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.run import Run, methods_of_seed, setting


class Interrupted(KeyboardInterrupt):
    """Stopped by SIGINT (Ctrl-C) with every run left resumable; the message says where."""


_STOP = threading.Event()


def request_stop(signum: int | None = None, frame: Any = None) -> None:
    """Ask the training loop of this process to stop at its next step (the SIGINT handler)."""
    _STOP.set()


def stop_requested() -> bool:
    return _STOP.is_set()


def clear_stop() -> None:
    """Forget an earlier stop request (a Ray worker process runs task after task)."""
    _STOP.clear()


def _is_stop_handler(handler: Any) -> bool:
    return handler is request_stop or bool(getattr(handler, "stops_training", False))


@contextmanager
def sigint_stops_training() -> Iterator[None]:
    """Within: SIGINT only sets the stop flag, which the loop reads at every step (no exception
    in the middle of an update or a file write). Outside the main thread: nothing (signals go
    to the main thread). In a job process (`executors.run_jobs`) the flag is the process's: a SIGINT
    received before training began stops it too."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if not _is_stop_handler(previous):
        _STOP.clear()  # this call owns SIGINT: a stale flag of an earlier run does not count
    signal.signal(signal.SIGINT, request_stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)


def refuse_resume_without_run(files: RunFiles, out: str | Path, method: str, seed: int) -> None:
    """`train --resume` continues a run: a folder without one is an error (another --method or
    --seed than the run's would otherwise start a new run silently)."""
    if files.manifest.exists():
        return
    others = methods_of_seed(out, seed)
    hint = (f"; {out} holds runs of seed {seed} of: {', '.join(others)} (--method must be the "
            f"run's)" if others else "")
    raise ValueError(f"--resume: {files.dir} holds no run of {method} seed {seed} to continue"
                     f"{hint}; drop --resume to start a new run")


def refuse_overwrite(files: RunFiles, method: str, seed: int) -> None:
    """A new run (not resumed) refuses a folder that holds one already."""
    if any(p.exists() for p in (files.checkpoint, files.manifest, files.policy)):
        raise ValueError(f"{files.dir} already holds a run of {method} seed {seed}: "
                         f"pass --resume to continue it, or another --out")


def check_same_run(run: Run, now: dict[str, Any]) -> None:
    """A resumed run must be the same experiment: say which settings contradict the one on disk."""
    differ = run.settings_differ(now)
    if differ:
        before = run.settings
        detail = ", ".join(f"{k}: {setting(before, k)!r} on disk, {setting(now, k)!r} now"
                           for k in differ)
        raise ValueError(f"{run.files.manifest}: cannot resume with different settings "
                         f"({detail}); use another --out to start a new run")


def finished_before(run: Run, method: Method, now: dict[str, Any], episodes: int) -> bool:
    """Resuming `run` with the settings `now`: True when it is finished already (done to
    `episodes` with a policy file of `method` that loads: nothing to do); False when it is to
    be trained (on from its checkpoint, or again from its seed when finished but its policy
    file is missing or unreadable: `retrain`). ValueError when `now` is another experiment."""
    if not run.exists():
        return False
    check_same_run(run, now)
    if run.status == "done" and run.episodes_done >= episodes:
        problem = _policy_problem(run.files, method)
        if problem is None:
            return True
        retrain(run.files, problem)
    return False


def retrain(files: RunFiles, problem: str) -> None:
    """A finished run whose policy file is gone (not kept by a fresh checkout) or unreadable is
    trained again from its seed. Its evaluations become stale by their key (the policy file's
    sha256); a copy of each is kept as the before-retrain record (`RunFiles.before_retrain_file`)
    for the comparison: on the same machine the retrain is identical, on another it need not be
    (docs/runs.md, 'Seeds and resumption'). An unreadable policy file is kept aside
    (`RunFiles.unreadable_policy`)."""
    for ev in files.eval_files():
        atomic_write_text(files.before_retrain_file(ev.stem.removeprefix("eval_")),
                          ev.read_text())
    files.checkpoint.unlink(missing_ok=True)
    if files.policy.exists():
        files.policy.replace(files.unreadable_policy)
    print(f"{files.dir}: finished, but {files.policy.name} {problem}: training it again from "
          f"its seed (identical on the same machine, not necessarily on another)", flush=True)


def _policy_problem(files: RunFiles, method: Method) -> str | None:
    """None when the run's policy file loads and is a policy of `method`; else what is wrong."""
    if not files.policy.is_file():
        return "is missing"
    try:
        check_policy_method(load_agent(files.policy), method, files.policy)
    except (ValueError, OSError) as exc:
        return f"is unreadable ({exc})"
    return None
