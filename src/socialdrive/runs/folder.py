"""The run folder is the contract: this module names every file of a run folder (and of the
results folder above it), the per-episode log written with each checkpoint, the policy file's
sha256 (the evaluation cache's key), and the run folder's lock (one writer per run folder).
Nobody else spells these file names.

A run folder `<runs>/<method slug>/seed<k>/` holds: `checkpoint.pt`, `policy.pt` (or SB3's
`model.zip`), `episodes.csv`, `run.json`, `tb/`, `.lock` while a writer holds it,
`eval_<backend>.json` (an evaluation, keyed by the policy file's sha256 and the evaluation
settings), `eval_<backend>.before-retrain.json` (the evaluation a retrain replaced) and
`policy.unreadable.pt` (a policy file that did not load, kept aside).

The lock is an OS lock (`fcntl.flock`, exclusive, non-blocking) on `<run dir>/.lock`, held by
`train` for the run's whole life and by an evaluation while it writes `eval_*.json`. A second
writer gets a ValueError naming the folder instead of mixing its files with the first's. The OS
releases the lock when its process ends, however it ends (a SIGKILLed run can be resumed at
once); a clean release also removes the file.

A results folder (`ResultsFiles`: the tables, hypotheses, reward curves and protocol.json above
`runs/`) has one writer too, by the same lock (`folder_lock`) on `<results>/.lock`: `reproduce`,
`table` (its --out) and `compare` (its --out) hold it for their whole life, so a second
command on the folder is refused at once, naming the folder and the first one's pid.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
import os
import re
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Any

from socialdrive.atomic import atomic_write_text

EPISODE_FIELDS = ("episode", "env_steps", "return", "length", "crashed", "success",
                  "avg_speed", "tv_intention", "wall_s")


def method_slug(method: str) -> str:
    """'Double DQN' -> 'double-dqn' (a folder name)."""
    return re.sub(r"[^a-z0-9]+", "-", method.lower()).strip("-")


class RunFiles:
    """The files of one (method, seed) run under `out`."""

    MANIFEST = "run.json"

    def __init__(self, out: str | Path, method: str, seed: int) -> None:
        self._name(Path(out) / method_slug(method) / f"seed{seed}")

    @classmethod
    def at(cls, run_dir: str | Path) -> RunFiles:
        """The files of the run folder `run_dir` itself."""
        files = cls.__new__(cls)
        files._name(Path(run_dir))
        return files

    def is_run(self) -> bool:
        """Whether the folder holds a run (its manifest)."""
        return self.manifest.is_file()

    def _name(self, run_dir: Path) -> None:
        self.dir = run_dir
        self.checkpoint = self.dir / "checkpoint.pt"
        self.policy = self.dir / "policy.pt"
        self.episodes = self.dir / "episodes.csv"
        self.manifest = self.dir / self.MANIFEST
        self.tensorboard = self.dir / "tb"
        self.lock_file = self.dir / ".lock"
        self.sb3_model = self.dir / "model.zip"  # SB3's policy file (its own format)
        self.unreadable_policy = self.dir / "policy.unreadable.pt"

    def eval_file(self, backend: str) -> Path:
        """The evaluation of this run's policy on `backend`."""
        return self.dir / f"eval_{backend}.json"

    def before_retrain_file(self, backend: str) -> Path:
        """The evaluation on `backend` of the policy a retrain replaced (kept for comparison)."""
        return self.dir / f"eval_{backend}.before-retrain.json"

    def eval_files(self) -> list[Path]:
        """The current evaluation files (every backend), not the before-retrain records."""
        return sorted(p for p in self.dir.glob("eval_*.json")
                      if not p.name.endswith(".before-retrain.json"))

    def write_episodes(self, rows: list[dict[str, Any]]) -> None:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=EPISODE_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        atomic_write_text(self.episodes, buf.getvalue())

    def read_episodes(self) -> list[dict[str, Any]]:
        if not self.episodes.is_file():
            raise FileNotFoundError(f"no episode log at {self.episodes}")
        with self.episodes.open(newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None or tuple(reader.fieldnames) != EPISODE_FIELDS:
                raise ValueError(f"{self.episodes}: header {reader.fieldnames}, want "
                                 f"{list(EPISODE_FIELDS)}")
            return list(reader)

    def write_manifest(self, data: dict[str, Any]) -> None:
        atomic_write_text(self.manifest, json.dumps(data, indent=2, sort_keys=True) + "\n")

    def read_manifest(self) -> dict[str, Any]:
        try:
            data = json.loads(self.manifest.read_text())
        except FileNotFoundError:
            raise
        except json.JSONDecodeError as exc:
            raise ValueError(f"{self.manifest}: not valid JSON (line {exc.lineno}): {exc.msg}"
                             ) from exc
        except UnicodeDecodeError as exc:
            raise ValueError(f"{self.manifest}: not a text file ({exc.reason})") from exc
        if not isinstance(data, dict):
            raise ValueError(f"{self.manifest}: a JSON {_json_kind(data)}, want a JSON object "
                             f"(the run's settings and status); delete the file or the run "
                             f"folder to start the run again")
        for key, want in (("settings", dict), ("status", str), ("episodes", int)):
            v = data.get(key)
            if v is not None and (not isinstance(v, want) or isinstance(v, bool)):
                raise ValueError(f"{self.manifest}: {key}={v!r} (a JSON {_json_kind(v)}), "
                                 f"want a JSON {_json_kind(want())}")
        return data

    def lock(self) -> AbstractContextManager[None]:
        """Hold the run folder's lock; ValueError naming the folder when another process holds it.

        Re-entrant within a process (a job holds it around training and evaluation, and each
        holds it too)."""
        return folder_lock(self.lock_file, self.dir, "this run")


def run_manifests(out: str | Path, seed: int | None = None) -> list[Path]:
    """The manifests of the runs under `out` (of one seed, or all), sorted."""
    return sorted(Path(out).glob(f"*/seed{'*' if seed is None else seed}/{RunFiles.MANIFEST}"))


def file_sha256(path: str | Path) -> str:
    """The hex sha256 of a file's bytes (a policy file's identity in the evaluation cache)."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class ResultsFiles:
    """The files of a results folder (`socialdrive reproduce --out`, `socialdrive table`)."""

    def __init__(self, out: str | Path) -> None:
        self.dir = Path(out)
        self.runs = self.dir / "runs"
        self.table2_csv = self.dir / "table2.csv"
        self.table2_md = self.dir / "table2.md"
        self.ablations_csv = self.dir / "ablations.csv"
        self.ablations_md = self.dir / "ablations.md"
        self.hypotheses_csv = self.dir / "hypotheses.csv"  # H1-H3 (studies/learners/hypotheses.py)
        self.hypotheses_md = self.dir / "hypotheses.md"
        self.protocol = self.dir / "protocol.json"
        self.reward_curves = self.dir / "reward_curves.png"
        self.lock_file = self.dir / ".lock"

    def tables(self) -> tuple[Path, ...]:
        """The files the tables of the folder are (`table.render_tables`): one set, written from
        one read of the runs; a file of the set that a new table does not produce is removed."""
        return (self.table2_csv, self.table2_md, self.ablations_csv, self.ablations_md,
                self.hypotheses_csv, self.hypotheses_md)

    def lock(self) -> AbstractContextManager[None]:
        """Hold the results folder's lock (`reproduce`, `table --out` and `compare --out` hold it
        for their whole life); ValueError naming the folder and the holder's pid when another
        process holds it. Re-entrant within a process."""
        return folder_lock(self.lock_file, self.dir, "this results folder")


def _json_kind(v: Any) -> str:
    for t, name in ((bool, "boolean"), (dict, "object"), (list, "array"), (str, "string"),
                    (int, "integer"), (float, "number")):
        if isinstance(v, t):
            return name
    return "null"


#: lock file (resolved path) -> [file descriptor, depth], the locks this process holds
_HELD: dict[str, list[int]] = {}


@contextmanager
def folder_lock(lock_file: Path, folder: Path, what: str) -> Iterator[None]:
    """Hold the OS lock on `lock_file` (the one writer of `folder`, the folder or file it
    guards; `what` says what the holder writes: "this run", "this results folder", ...) for the
    block; ValueError naming `folder` and the holder's pid when another process holds it.
    Re-entrant within a process. A clean release removes the file (and its folder, when the lock
    made it and nothing was written into it); the OS releases the lock when the process ends,
    however it ends."""
    key = str(lock_file.resolve())
    held = _HELD.get(key)
    if held is not None:
        held[1] += 1
        try:
            yield
        finally:
            held[1] -= 1
        return
    created = not lock_file.parent.exists()
    fd = _acquire(lock_file, folder, what)
    _HELD[key] = [fd, 1]
    try:
        yield
    finally:
        del _HELD[key]
        try:  # unlink while still holding the lock: a waiter re-checks the inode (_acquire)
            lock_file.unlink(missing_ok=True)
            if created:  # a folder made for the lock that nothing was written into: not left
                lock_file.parent.rmdir()
        except OSError:
            pass
        os.close(fd)


def _acquire(path: Path, folder: Path, what: str) -> int:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot write to {path.parent}: {exc.strerror or exc}") from exc
    for _ in range(10):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ValueError(f"cannot lock {folder}: {path}: {exc.strerror or exc}") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_pid(fd)
            os.close(fd)
            raise ValueError(
                f"{folder} is in use: another process{f' (pid {holder})' if holder else ''} "
                f"is writing {what} (it holds {path.name}); wait for it to end or stop it, "
                f"or use another --out") from None
        except OSError as exc:
            os.close(fd)
            raise ValueError(f"cannot lock {folder}: {exc.strerror or exc}") from exc
        try:  # the file we locked may have been unlinked by its last holder: lock the new one
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            return fd
        os.close(fd)
    raise ValueError(f"cannot lock {folder}: {path} keeps changing")


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None
