"""Atomic file output: write to a temporary file beside the target, then `os.replace`.

A crash never leaves a half-written result: readers see the old file or the new one.
`atomic_write_files` does it for a set of files that belong together (a results folder's
tables, a comparison): every file is written to its temporary file first, and only then are
they all moved into place, so a failure while writing leaves every old file as it was.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file in ``path``'s folder, then move it onto ``path``."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # keep the suffix: some writers (pyAgrum's saveBN) choose the format by it
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise ValueError(f"cannot write to {path.parent}: {exc.strerror or exc}") from exc
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, a lost permission: the old file stays as it was
        Path(tmp).unlink(missing_ok=True)
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}; nothing was "
                         f"written") from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def atomic_write_files(files: Mapping[str | os.PathLike[str], str | bytes],
                       remove: Iterable[str | os.PathLike[str]] = ()) -> list[Path]:
    """Write the set `files` (path -> text, UTF-8, or bytes) or none of it, then delete the
    files `remove` names (files of the set the new one does not hold). Every file is written to
    a temporary file beside it first; only when all are written are they moved into place (one
    `os.replace` each), so a failure while writing (a full disk, a lost permission, an error,
    Ctrl-C) leaves every file as it was. Returns the paths written, in order."""
    staged: list[tuple[Path, str]] = []
    target: Path | None = None
    ready = False
    try:
        for target, content in ((Path(p), c) for p, c in files.items()):
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix,
                                       dir=target.parent)
            staged.append((target, tmp))
            with os.fdopen(fd, "wb") as f:
                f.write(content.encode("utf-8") if isinstance(content, str) else content)
            os.chmod(tmp, 0o666 & ~_umask())
        ready = True
    except OSError as exc:
        raise ValueError(f"cannot write {target}: {exc.strerror or exc}; nothing was "
                         f"written") from exc
    finally:
        if not ready:  # failed (or interrupted) before every file was written: none moves
            for _, tmp in staged:
                Path(tmp).unlink(missing_ok=True)
    try:
        for target, tmp in staged:
            os.replace(tmp, target)
        for path in remove:
            Path(path).unlink(missing_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot write {target}: {exc.strerror or exc}") from exc
    finally:
        for _, tmp in staged:
            Path(tmp).unlink(missing_ok=True)
    return [path for path, _ in staged]
