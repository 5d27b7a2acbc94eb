"""Where a training run keeps its files, and the per-episode log written with each checkpoint."""

from __future__ import annotations

import csv
import io
import json
import re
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

    def __init__(self, out: str | Path, method: str, seed: int) -> None:
        self.dir = Path(out) / method_slug(method) / f"seed{seed}"
        self.checkpoint = self.dir / "checkpoint.pt"
        self.policy = self.dir / "policy.pt"
        self.episodes = self.dir / "episodes.csv"
        self.manifest = self.dir / "run.json"
        self.tensorboard = self.dir / "tb"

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
            return json.loads(self.manifest.read_text())
        except FileNotFoundError:
            raise
        except json.JSONDecodeError as exc:
            raise ValueError(f"{self.manifest}: not valid JSON (line {exc.lineno}): {exc.msg}"
                             ) from exc
