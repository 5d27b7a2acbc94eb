"""Atomic CSV output: readers never see a partial file (see `socialdrive.atomic`)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from socialdrive.atomic import atomic_write


def write_csv_atomic(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write ``frame`` (no index) to ``path`` atomically; returns the path."""
    return atomic_write(path, lambda tmp: frame.to_csv(tmp, index=False))
