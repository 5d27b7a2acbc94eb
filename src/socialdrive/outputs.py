"""Checks on a command's output paths, made before any work: an output is never a directory,
never one of the command's inputs, and never another output of the same command.

Every CLI command that writes files calls `check_outputs` at its edge with its inputs and
outputs named by their options, so that the error names the option and the path.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

PathLike = str | os.PathLike[str] | None


def _same(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """The same file: equal resolved paths (links followed), or hard links of one file."""
    if Path(a).expanduser().resolve() == Path(b).expanduser().resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist yet
        return False


def check_outputs(outputs: Mapping[str, PathLike],
                  inputs: Mapping[str, PathLike] | None = None) -> None:
    """Raise ValueError when an output (option name -> path, None for unused options) is an
    existing directory, is the same file as an input, or as another output.
    """
    ins = [(n, p) for n, p in (inputs or {}).items() if p is not None]
    outs = [(n, p) for n, p in outputs.items() if p is not None]
    for i, (name, p) in enumerate(outs):
        if Path(p).is_dir():
            raise ValueError(f"{name} {p} is a directory; give a file path")
        for in_name, q in ins:
            if _same(p, q):
                raise ValueError(f"{name} {p} is the input {in_name} {q}: an output never "
                                 f"overwrites an input; choose another path")
        for other, q in outs[:i]:
            if _same(p, q):
                raise ValueError(f"{name} {p} and {other} {q} are the same file; give each "
                                 f"output its own path")
