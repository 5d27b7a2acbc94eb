"""NGSIM US-101: read trajectory files (three layouts, SI units, streamed in chunks) and
extract the lane-change conflict cases of the paper's Section V.

Design notes: ``docs/DESIGN.md`` section 2.  Axes: ``y`` is longitudinal (NGSIM Local_Y),
``x`` lateral (Local_X); all SI.
"""

from socialdrive.ngsim.cases import CaseRule, CaseTables, extract_cases
from socialdrive.ngsim.errors import NgsimFormatError
from socialdrive.ngsim.frames import case_frames
from socialdrive.ngsim.lanes import LaneChangeRule, find_lane_changes
from socialdrive.ngsim.layouts import Layout, detect_layout
from socialdrive.ngsim.pipeline import PipelineResult, run_pipeline
from socialdrive.ngsim.reader import iter_chunks, iter_vehicles, read_trajectories
from socialdrive.ngsim.store import TrajectoryStore, build_store
from socialdrive.ngsim.validate import ReadStats

__all__ = [
    "CaseRule", "CaseTables", "LaneChangeRule", "Layout", "NgsimFormatError",
    "PipelineResult", "ReadStats", "TrajectoryStore", "build_store", "case_frames",
    "detect_layout", "extract_cases", "find_lane_changes", "iter_chunks", "iter_vehicles",
    "read_trajectories", "run_pipeline",
]
