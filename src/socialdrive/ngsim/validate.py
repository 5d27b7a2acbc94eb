"""Checks of NGSIM rows, and the documented repairs.

Every check names the file and the 1-based line (counting the header) or the vehicle id.

Errors (:class:`~socialdrive.ngsim.errors.NgsimFormatError`, a ``ValueError``):

* a cell that is not a number, an empty cell or NaN, a non-integer id/frame/lane/class,
  a negative id, an id or frame number above 2**25 - 1;
* a file that ends mid-line (no final newline: the last row may be cut off);
* two rows for the same (recording, vehicle, frame) with different values;
* more than :data:`MAX_RECORDINGS` distinct ``Global_Time - 100 * Frame_ID`` values (the
  time columns disagree: Global_Time is not Frame_ID * 100 ms plus a per-period constant).

Repairs (counted in :class:`ReadStats`, never silent):

* blank lines are skipped (they still count for line numbers);
* rows that repeat another row exactly (same key, same values) are dropped: the combined
  public CSV holds such copies;
* a jump in a vehicle's Frame_ID splits its trajectory into *segments*
  (:func:`segment_ids`); every later step uses only frames of one whole segment, never
  interpolates across a gap.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.ngsim.columns import INTEGER_COLUMNS, MAX_ID, NON_NEGATIVE_COLUMNS
from socialdrive.ngsim.errors import NgsimFormatError

#: More recording periods than this means the time columns are inconsistent.
MAX_RECORDINGS = 16


@dataclass
class ReadStats:
    """What reading one file found and repaired."""

    path: str = ""
    layout: str = ""
    data_lines: int = 0
    blank_lines: int = 0
    other_location_rows: int = 0
    rows: int = 0
    duplicates_dropped: int = 0
    frame_gaps: int = 0
    recordings: set[int] = field(default_factory=set)

    def summary(self) -> str:
        """One line for the CLI."""
        return (f"{self.path}: layout {self.layout}, {self.rows} rows kept of "
                f"{self.data_lines} data lines ({self.blank_lines} blank, "
                f"{self.other_location_rows} other locations), "
                f"{self.duplicates_dropped} exact duplicate rows dropped, "
                f"{self.frame_gaps} frame gaps (trajectories split there), "
                f"{len(self.recordings)} recording period(s)")


def _first_bad(lines: np.ndarray, bad: np.ndarray) -> tuple[int, int] | None:
    """(position, line) of the first True in ``bad`` or None."""
    if not bad.any():
        return None
    pos = int(np.flatnonzero(bad)[0])
    return pos, int(lines[pos])


def _column_problem(
    name: str, column: pd.Series, lines: np.ndarray
) -> tuple[int, str, pd.Series]:
    """(line of the first problem or 0, message, numeric column) for one native column."""
    numeric = column
    if not pd.api.types.is_numeric_dtype(column):
        numeric = pd.to_numeric(column, errors="coerce")
        hit = _first_bad(lines, (numeric.isna() & column.notna()).to_numpy())
        if hit:
            return hit[1], f"{column.iloc[hit[0]]!r} is not a number", numeric
    values = numeric.to_numpy(dtype=np.float64)
    hit = _first_bad(lines, np.isnan(values))
    if hit:
        return hit[1], "missing value (empty cell or NaN)", numeric
    hit = _first_bad(lines, ~np.isfinite(values))
    if hit:
        return hit[1], f"{values[hit[0]]!r} is not finite", numeric
    if name in INTEGER_COLUMNS:
        hit = _first_bad(lines, values != np.floor(values))
        if hit:
            return hit[1], f"{values[hit[0]]!r} is not an integer", numeric
    if name in NON_NEGATIVE_COLUMNS:
        hit = _first_bad(lines, values < 0)
        if hit:
            return hit[1], f"{values[hit[0]]!r} is negative", numeric
    if name in ("Vehicle_ID", "Frame_ID", "Preceding", "Following"):
        hit = _first_bad(lines, values > MAX_ID)
        if hit:
            return hit[1], f"{values[hit[0]]!r} exceeds {MAX_ID}", numeric
    return 0, "", numeric


def check_native_chunk(raw: pd.DataFrame, columns: tuple[str, ...], path: Path) -> pd.DataFrame:
    """Check the native columns of one chunk; return them as numbers (int64 or float64).

    ``raw`` must hold ``line`` (1-based source line).  The error names the earliest line
    with a problem in this chunk.

    Raises:
        NgsimFormatError: a non-numeric, empty/NaN, non-finite, non-integer, negative or
            out-of-range cell.
    """
    lines = raw["line"].to_numpy()
    problems: list[tuple[int, str, str]] = []
    out: dict[str, pd.Series] = {"line": raw["line"]}
    for name in columns:
        line, message, numeric = _column_problem(name, raw[name], lines)
        if line:
            problems.append((line, name, message))
        out[name] = numeric
    if problems:
        line, name, message = min(problems)
        raise NgsimFormatError(path, message, line=line, column=name)
    frame = pd.DataFrame(out)
    for name in columns:
        if name in INTEGER_COLUMNS and frame[name].dtype != np.int64:
            frame[name] = frame[name].astype(np.int64)
    return frame


def check_recordings(
    recording: np.ndarray, lines: np.ndarray, stats: ReadStats, path: Path
) -> None:
    """Add this chunk's recording epochs to ``stats``; too many means bad time columns."""
    new = set(np.unique(recording).tolist()) - stats.recordings
    if len(stats.recordings) + len(new) <= MAX_RECORDINGS:
        stats.recordings |= new
        return
    seen = set(stats.recordings)
    for value, line in zip(recording.tolist(), lines.tolist(), strict=True):
        if value not in seen:
            seen.add(value)
            if len(seen) > MAX_RECORDINGS:
                raise NgsimFormatError(
                    path, f"Global_Time - 100 * Frame_ID = {value} ms is the "
                    f"{len(seen)}th distinct value: Global_Time and Frame_ID disagree "
                    f"(expected one constant per recording period)", line=line,
                    column="Global_Time")


def sort_by_key(frame: pd.DataFrame) -> pd.DataFrame:
    """Sort an SI frame by (recording, vehicle_id, frame, line), stable."""
    return frame.sort_values(["recording", "vehicle_id", "frame", "line"], kind="stable",
                             ignore_index=True)


def duplicate_mask(recording: np.ndarray, vehicle: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """True for every row (sorted by key) whose key equals the previous row's key."""
    same = np.zeros(len(frame), dtype=bool)
    if len(frame) > 1:
        same[1:] = ((recording[1:] == recording[:-1]) & (vehicle[1:] == vehicle[:-1])
                    & (frame[1:] == frame[:-1]))
    return same


def drop_exact_duplicates(
    columns: dict[str, np.ndarray], lines: np.ndarray, path: Path, stats: ReadStats
) -> np.ndarray:
    """Keep-mask for key-sorted columns: drop exact repeats, refuse conflicting ones.

    Args:
        columns: equal-length arrays sorted by key; must include ``recording``,
            ``vehicle_id`` and ``frame``; every array is compared.
        lines: the source line of every row (not compared).

    Raises:
        NgsimFormatError: two rows share (recording, vehicle, frame) but differ in a value.
    """
    dup = duplicate_mask(columns["recording"], columns["vehicle_id"], columns["frame"])
    if not dup.any():
        return np.ones(len(dup), dtype=bool)
    idx = np.flatnonzero(dup)
    for name, values in columns.items():
        differs = values[idx] != values[idx - 1]
        if differs.any():
            i = int(idx[np.flatnonzero(differs)[0]])
            raise NgsimFormatError(
                path, f"frame {int(columns['frame'][i])} appears twice with different "
                f"{name} ({values[i - 1]!r} at line {int(lines[i - 1])}, {values[i]!r} at "
                f"line {int(lines[i])})", vehicle_id=int(columns["vehicle_id"][i]),
                line=int(lines[i]))
    stats.duplicates_dropped += int(dup.sum())
    return ~dup


def segment_ids(recording: np.ndarray, vehicle: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Segment number of every row of key-sorted, duplicate-free arrays.

    A segment is a run of rows of one vehicle whose frames go up by exactly 1.  A new
    segment starts at every new (recording, vehicle) and at every frame gap.  Returns
    int32 ids 0, 1, ... in row order.
    """
    n = len(frame)
    starts = np.ones(n, dtype=bool)
    if n > 1:
        starts[1:] = ((recording[1:] != recording[:-1]) | (vehicle[1:] != vehicle[:-1])
                      | (frame[1:] != frame[:-1] + 1))
    return (np.cumsum(starts) - 1).astype(np.int32)


def segment_within_vehicle(
    recording: np.ndarray, vehicle: np.ndarray, segment: np.ndarray
) -> np.ndarray:
    """Renumber global segment ids (from :func:`segment_ids`) 0, 1, ... within each vehicle."""
    n = len(segment)
    if n == 0:
        return segment.astype(np.int32)
    new_vehicle = np.r_[True, (vehicle[1:] != vehicle[:-1]) | (recording[1:] != recording[:-1])]
    first = segment[np.flatnonzero(new_vehicle)][np.cumsum(new_vehicle) - 1]
    return (segment - first).astype(np.int32)


def count_gaps(recording: np.ndarray, vehicle: np.ndarray, segment: np.ndarray) -> int:
    """Number of frame gaps: segment starts that are not the start of a new vehicle."""
    if len(segment) < 2:
        return 0
    new_segment = segment[1:] != segment[:-1]
    same_vehicle = (vehicle[1:] == vehicle[:-1]) & (recording[1:] == recording[:-1])
    return int((new_segment & same_vehicle).sum())
