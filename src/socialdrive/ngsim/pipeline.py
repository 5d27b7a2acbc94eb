"""The whole NGSIM pipeline in one call: read (streaming) -> cases -> per-frame features."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from socialdrive.ngsim.cases import CASE_COLUMNS, CaseRule, CaseTables, extract_cases
from socialdrive.ngsim.frame_features import case_frames
from socialdrive.ngsim.store import build_store
from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE
from socialdrive.ngsim.validate import ReadStats


@dataclass
class PipelineResult:
    """Public tables (private helper columns removed) and the reading statistics."""

    cases: pd.DataFrame
    frames: pd.DataFrame | None
    rejected: pd.DataFrame
    stats: ReadStats

    def counts(self) -> dict[str, int]:
        return CaseTables(self.cases, self.rejected).counts()

    def summary(self) -> str:
        """A few lines for the CLI."""
        c = self.counts()
        reasons = self.rejected["reason"].value_counts()
        lines = [self.stats.summary(),
                 f"lane changes found: {c['cases'] + len(self.rejected)}; "
                 f"rejected: {len(self.rejected)}"]
        lines += [f"  {n:5d}  {reason}" for reason, n in reasons.items()]
        lines.append(f"cases: {c['cases']} (yielding {c['yielding']}, passing {c['passing']})")
        return "\n".join(lines)


def run_pipeline(
    path: str | Path,
    *,
    with_frames: bool = True,
    rule: CaseRule | None = None,
    chunksize: int = DEFAULT_CHUNKSIZE,
    progress: bool | None = False,
    on_chunk: Callable[[int], None] | None = None,
    feature_set: str = "paper",
) -> PipelineResult:
    """Read an NGSIM file and extract its lane-change conflict cases (and frames).

    Raises:
        NgsimFormatError: bad input, naming the file and line or vehicle.
    """
    store = build_store(path, chunksize=chunksize, progress=progress, on_chunk=on_chunk)
    tables = extract_cases(store, rule)
    frames = case_frames(store, tables.cases, feature_set) if with_frames else None
    return PipelineResult(cases=tables.cases[list(CASE_COLUMNS)], frames=frames,
                          rejected=tables.rejected, stats=store.stats)
