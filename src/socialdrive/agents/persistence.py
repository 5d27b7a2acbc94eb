"""Agent files: one torch file per policy or checkpoint, written atomically, read with clear errors."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from socialdrive.atomic import atomic_write

FORMAT = "socialdrive-agent/1"


def save_payload(path: str | os.PathLike[str], payload: dict[str, Any]) -> Path:
    """Write `payload` (tensors, numbers, strings, lists, dicts) to `path` atomically."""
    data = {"format": FORMAT, **payload}

    def write(tmp: Path) -> None:
        try:
            torch.save(data, tmp)
        except RuntimeError as exc:  # torch's zip writer: a full disk is "unexpected pos ..."
            raise OSError(f"torch.save failed, the disk may be full "
                          f"({' '.join(str(exc).split())})") from exc

    return atomic_write(path, write)


def load_payload(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read an agent file; FileNotFoundError or ValueError naming the file when it is not one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"agent file not found: {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds on corrupt input
        raise ValueError(f"{path}: not a readable agent file ({type(exc).__name__}: {exc})") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"{path}: not a socialdrive agent file (format {got!r}, want {FORMAT!r})")
    return data


def require(data: dict[str, Any], key: str, path: str | os.PathLike[str]) -> Any:
    if key not in data:
        raise ValueError(f"{path}: agent file lacks the key {key!r}")
    return data[key]
