"""The jobs the executors' tests run in other processes (Ray tasks, job processes), in a module of
their own that imports nothing heavy: a worker imports a job's module before it runs it, and the
workers the tests kill are started again, so a light module keeps each start to a bare
interpreter's."""

import json
import os
import signal
import time
from pathlib import Path


def dies_once_after_its_first_checkpoint(marker: str, job):
    """A job whose process SIGKILLs itself right after the run's first checkpoint, once: the
    marker file (episodes at the checkpoint, pid) keeps the retry from dying again."""
    if not os.path.exists(marker):
        from socialdrive.runs import train as train_module

        write = train_module._checkpoint

        def checkpoint_then_die(agent, files, rows, wall):
            write(agent, files, rows, wall)
            Path(marker).write_text(json.dumps({"episodes": len(rows), "pid": os.getpid()}))
            os.kill(os.getpid(), signal.SIGKILL)

        train_module._checkpoint = checkpoint_then_die
    return {**job(), "pid": os.getpid()}


def raises_bad_input(counter: str):
    with open(counter, "a") as f:
        f.write("x")
    raise ValueError("bad input in a Ray task")


def busy(seconds: float = 600.0):
    """Python code (a SIGINT handler runs between its steps), as a training loop."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        time.sleep(0.05)
    return {}


def always_dies():
    os.kill(os.getpid(), signal.SIGKILL)


def sleeps_in_c(started: str):
    Path(started).write_text(str(os.getpid()))
    time.sleep(300)  # one C call: a SIGINT handler runs only after it


def fails_with_bad_input():
    raise ValueError("bad input in job 1")


def sleeps(seconds: float = 120.0):
    time.sleep(seconds)
    return {}
