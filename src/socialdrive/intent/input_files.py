"""The one check of an input path of the intent commands: an existing file, not a folder."""

from __future__ import annotations

import os
from pathlib import Path


def existing_file(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` as a Path; ValueError naming it when it is a directory or does not exist.

    ``what`` names the kind of file in the message (``"frames"``, ``"model"``, ...).
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{p}: is a directory, not a {what} file; give the file's path")
    if not p.is_file():
        raise ValueError(f"{p}: {what} file not found")
    return p
