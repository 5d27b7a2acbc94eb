"""NGSIM US-101: read trajectory files (three layouts, SI units, streamed in chunks) and
extract the lane-change conflict cases of the paper's Section V.

Design notes: ``docs/ngsim.md``.  Axes: ``y`` is longitudinal (NGSIM Local_Y),
``x`` lateral (Local_X); all SI.

The names below are imported on first use (PEP 562), so that importing a light submodule
(:mod:`socialdrive.ngsim.streaming`, read by the CLI at start-up) does not import pandas.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from socialdrive.lazy import lazy_names

#: Public name -> the submodule that defines it.
_WHERE: dict[str, str] = {
    "CaseRule": "cases", "CaseTables": "cases", "extract_cases": "cases",
    "NgsimFormatError": "errors", "case_frames": "frame_features",
    "LaneChangeRule": "lanes", "find_lane_changes": "lanes",
    "Layout": "layouts", "detect_layout": "layouts",
    "PipelineResult": "pipeline", "run_pipeline": "pipeline",
    "iter_chunks": "reader", "iter_vehicles": "reader", "read_trajectories": "reader",
    "TrajectoryStore": "store", "build_store": "store", "ReadStats": "validate",
}

__all__ = [
    "CaseRule", "CaseTables", "LaneChangeRule", "Layout", "NgsimFormatError",
    "PipelineResult", "ReadStats", "TrajectoryStore", "build_store", "case_frames",
    "detect_layout", "extract_cases", "find_lane_changes", "iter_chunks", "iter_vehicles",
    "read_trajectories", "run_pipeline",
]

if TYPE_CHECKING:
    from socialdrive.ngsim.cases import CaseRule, CaseTables, extract_cases
    from socialdrive.ngsim.errors import NgsimFormatError
    from socialdrive.ngsim.frame_features import case_frames
    from socialdrive.ngsim.lanes import LaneChangeRule, find_lane_changes
    from socialdrive.ngsim.layouts import Layout, detect_layout
    from socialdrive.ngsim.pipeline import PipelineResult, run_pipeline
    from socialdrive.ngsim.reader import iter_chunks, iter_vehicles, read_trajectories
    from socialdrive.ngsim.store import TrajectoryStore, build_store
    from socialdrive.ngsim.validate import ReadStats


__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
