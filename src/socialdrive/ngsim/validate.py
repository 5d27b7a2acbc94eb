"""Checks of NGSIM rows, and the documented repairs.

Every check names the file and the 1-based line (counting the header) or the vehicle id.

Errors (:class:`~socialdrive.ngsim.errors.NgsimFormatError`, a ``ValueError``):

* a cell that is not a number, an empty cell or NaN, a non-integer id/frame/lane/class,
  a negative id, an id or frame number above 2**25 - 1;
* a file that ends mid-line (no final newline: the last row may be cut off);
* two rows for the same (recording, vehicle, frame) with different values;
* more than :data:`MAX_RECORDINGS` distinct ``Global_Time - 100 * Frame_ID`` values (the
  time columns disagree: Global_Time is not Frame_ID * 100 ms plus a per-period constant);
* impossible speeds (:class:`Plausibility`): every ``v_Vel`` 0, or more than
  :data:`MAX_NEGATIVE_SPEED_SHARE` of the rows with a negative ``v_Vel``;
* lengths in metres labelled as feet (:class:`Plausibility`): two of the median vehicle
  length, vehicle width and spacing of adjacent lanes far below any real one in feet.

Warnings (:class:`~socialdrive.ngsim.errors.NgsimDataWarning`; the rows are kept):

* a few negative speeds (at most :data:`MAX_NEGATIVE_SPEED_SHARE` of the rows): tracking
  noise of a (nearly) stopped vehicle, which real NGSIM data can hold.

Repairs (counted in :class:`ReadStats`, never silent):

* blank lines are skipped (they still count for line numbers);
* rows that repeat another row exactly (same key, same values) are dropped: the combined
  public CSV holds such copies;
* a jump in a vehicle's Frame_ID splits its trajectory into *segments*
  (:func:`segment_ids`); every later step uses only frames of one whole segment, never
  interpolates across a gap.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.ngsim.columns import INTEGER_COLUMNS, MAX_ID, NON_NEGATIVE_COLUMNS
from socialdrive.ngsim.errors import NgsimDataWarning, NgsimFormatError
from socialdrive.text import plain_number

#: More recording periods than this means the time columns are inconsistent.
MAX_RECORDINGS = 16

#: More rows with a negative v_Vel than this share: not noise, the column is wrong.
MAX_NEGATIVE_SPEED_SHARE = 0.01
#: Medians below these (feet) mean the lengths are metres (see :class:`Plausibility`).
MIN_MEDIAN_LENGTH_FT = 8.0
MIN_MEDIAN_WIDTH_FT = 3.5
MIN_LANE_SPACING_FT = 7.0
#: Lanes whose spacing is measured: the main lanes (US-101: 1..5 and the auxiliary lane 6;
#: the ramps 7 and 8 overlap the others laterally).
SPACING_LANES = range(1, 7)
#: A lane needs this many rows for its median lateral position to count.
MIN_LANE_ROWS = 20


@dataclass
class ReadStats:
    """What reading one file found and repaired.

    ``data_lines`` counts the non-blank lines after the header; ``rows`` the rows of those
    that were read (US-101 rows of a combined file), *before* exact duplicates are dropped;
    :attr:`kept_rows` the rows left after that (what the store / table holds).
    """

    path: str = ""
    layout: str = ""
    data_lines: int = 0
    blank_lines: int = 0
    other_location_rows: int = 0
    rows: int = 0
    duplicates_dropped: int = 0
    frame_gaps: int = 0
    recordings: set[int] = field(default_factory=set)
    #: Rows with v_Vel < 0 (kept; a warning) and the line of the first one (0: none).
    negative_speeds: int = 0
    first_negative_speed_line: int = 0

    @property
    def kept_rows(self) -> int:
        """Rows kept: the rows read minus the exact duplicates dropped."""
        return self.rows - self.duplicates_dropped

    def summary(self) -> str:
        """One line for the CLI."""
        return (f"{self.path}: layout {self.layout}, {self.kept_rows} rows kept of "
                f"{self.data_lines} data lines ({self.blank_lines} blank, "
                f"{self.other_location_rows} other locations), "
                f"{self.duplicates_dropped} exact duplicate rows dropped, "
                f"{self.frame_gaps} frame gaps (trajectories split there), "
                f"{len(self.recordings)} recording period(s)"
                + (f", {self.negative_speeds} negative speed(s) kept (first at line "
                   f"{self.first_negative_speed_line})" if self.negative_speeds else ""))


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
        return hit[1], f"{plain_number(values[hit[0]])} is not finite", numeric
    if name in INTEGER_COLUMNS:
        hit = _first_bad(lines, values != np.floor(values))
        if hit:
            return hit[1], f"{plain_number(values[hit[0]])} is not an integer", numeric
    if name in NON_NEGATIVE_COLUMNS:
        hit = _first_bad(lines, values < 0)
        if hit:
            return hit[1], f"{plain_number(values[hit[0]])} is negative", numeric
    if name in ("Vehicle_ID", "Frame_ID", "Preceding", "Following"):
        hit = _first_bad(lines, values > MAX_ID)
        if hit:
            return hit[1], f"{plain_number(values[hit[0]])} exceeds {MAX_ID}", numeric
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
                f"{name} ({plain_number(values[i - 1])} at line {int(lines[i - 1])}, "
                f"{plain_number(values[i])} at line {int(lines[i])})", vehicle_id=int(columns["vehicle_id"][i]),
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


def _median(hist: np.ndarray, resolution: float) -> float:
    """Median of the values binned by :meth:`Plausibility._bins` (nan when empty)."""
    total = int(hist.sum())
    if total == 0:
        return float("nan")
    return float(np.searchsorted(np.cumsum(hist), (total + 1) / 2) * resolution)


@dataclass
class Plausibility:
    """Streaming robust statistics of a file's native columns, for the checks that need
    the whole file: impossible speeds, and metres labelled as feet.

    Metres labelled as feet: NGSIM stores feet.  US-101 cars are about 15 ft (4.6 m) long
    and 6 ft (1.8 m) wide, its lanes about 12 ft (3.7 m) wide.  Data in metres would show
    medians near 4.6, 1.8 and 3.7 in the feet columns.  The medians (robust to a few odd
    rows) of v_Length and v_Width (motorcycles, v_Class 1, left out when there are others)
    and of the spacing between the median Local_X of adjacent main lanes are compared with
    :data:`MIN_MEDIAN_LENGTH_FT`, :data:`MIN_MEDIAN_WIDTH_FT` and
    :data:`MIN_LANE_SPACING_FT`, about half of any real value and twice the metric one.
    Two of the three below their limit refuse the file: metric data shows all three, while
    one odd statistic alone (e.g. lane ids that do not follow Local_X in a few lanes) is
    not enough to refuse real data.
    Medians are taken from histograms of :data:`RESOLUTION_FT` bins, so memory does not grow
    with the file.
    """

    RESOLUTION_FT = 0.1
    MAX_FT = 500.0

    rows: int = 0
    zero_speeds: int = 0
    first_negative_value: float = 0.0
    length: np.ndarray = field(default_factory=lambda: Plausibility._empty())
    length_moto: np.ndarray = field(default_factory=lambda: Plausibility._empty())
    width: np.ndarray = field(default_factory=lambda: Plausibility._empty())
    width_moto: np.ndarray = field(default_factory=lambda: Plausibility._empty())
    lane_x: dict[int, np.ndarray] = field(default_factory=dict)

    @staticmethod
    def _empty() -> np.ndarray:
        return np.zeros(int(Plausibility.MAX_FT / Plausibility.RESOLUTION_FT) + 1, np.int64)

    def _bins(self, values: np.ndarray) -> np.ndarray:
        n = len(self.length)
        idx = np.clip(np.round(values / self.RESOLUTION_FT), 0, n - 1).astype(np.int64)
        return np.bincount(idx, minlength=n)

    def add(self, native: pd.DataFrame, stats: ReadStats) -> None:
        """Add one checked native chunk (feet, ft/s; ``line`` column)."""
        speed = native["v_Vel"].to_numpy(dtype=np.float64)
        self.rows += len(speed)
        self.zero_speeds += int((speed == 0).sum())
        negative = speed < 0
        if negative.any():
            if not stats.negative_speeds:
                first = int(np.flatnonzero(negative)[0])
                stats.first_negative_speed_line = int(native["line"].iloc[first])
                self.first_negative_value = float(speed[first])
            stats.negative_speeds += int(negative.sum())
        moto = native["v_Class"].to_numpy() == 1
        for name, hist, hist_moto in (("v_Length", self.length, self.length_moto),
                                      ("v_Width", self.width, self.width_moto)):
            values = native[name].to_numpy(dtype=np.float64)
            hist += self._bins(values[~moto])
            hist_moto += self._bins(values[moto])
        lane = native["Lane_ID"].to_numpy()
        x = native["Local_X"].to_numpy(dtype=np.float64)
        for value in np.unique(lane[(lane >= SPACING_LANES.start) & (lane < SPACING_LANES.stop)]):
            key = int(value)
            if key not in self.lane_x:
                self.lane_x[key] = self._empty()
            self.lane_x[key] += self._bins(x[lane == value])

    def medians(self) -> dict[str, float]:
        """Median vehicle length and width (ft) and median spacing of adjacent lanes (ft)."""
        r = self.RESOLUTION_FT
        length = self.length if self.length.any() else self.length_moto
        width = self.width if self.width.any() else self.width_moto
        lane_x = {k: _median(h, r) for k, h in sorted(self.lane_x.items())
                  if h.sum() >= MIN_LANE_ROWS}
        spacing = [lane_x[k + 1] - lane_x[k] for k in lane_x if k + 1 in lane_x]
        return {"v_Length": _median(length, r), "v_Width": _median(width, r),
                "lane spacing": float(np.median(spacing)) if spacing else float("nan")}

    def check(self, path: Path, stats: ReadStats) -> None:
        """Raise on impossible speeds or metric lengths; warn on a few negative speeds.

        Raises:
            NgsimFormatError: see the module docstring.
        """
        if self.rows == 0:
            return
        if self.zero_speeds == self.rows:
            raise NgsimFormatError(
                path, f"every v_Vel is 0 ({self.rows} rows): no vehicle moves, so the speed "
                f"column is empty or is not NGSIM's v_Vel (ft/s)", column="v_Vel")
        neg = stats.negative_speeds
        if neg:
            share = neg / self.rows
            first = (f"first at line {stats.first_negative_speed_line}: "
                     f"{plain_number(self.first_negative_value)} ft/s")
            if share > MAX_NEGATIVE_SPEED_SHARE:
                raise NgsimFormatError(
                    path, f"{neg} of {self.rows} rows ({100 * share:.1f} %) have a negative "
                    f"v_Vel ({first}); NGSIM speeds are >= 0 along the direction of travel, "
                    f"and more than {100 * MAX_NEGATIVE_SPEED_SHARE:g} % negative is not "
                    f"tracking noise: the column is not a speed, or its sign is reversed",
                    column="v_Vel")
            warnings.warn(f"{path}: {neg} row(s) with a negative v_Vel ({first}), kept: at "
                          f"most {100 * MAX_NEGATIVE_SPEED_SHARE:g} % of the rows is read as "
                          f"tracking noise", NgsimDataWarning, stacklevel=2)
        m = self.medians()
        limits = {"v_Length": MIN_MEDIAN_LENGTH_FT, "v_Width": MIN_MEDIAN_WIDTH_FT,
                  "lane spacing": MIN_LANE_SPACING_FT}
        low = [name for name, limit in limits.items() if m[name] < limit]
        if len(low) >= 2:
            measured = ", ".join(
                f"median {name} {m[name]:.1f} ft"
                + (f" (below {limits[name]:g} ft)" if name in low else "")
                for name in limits if not np.isnan(m[name]))
            raise NgsimFormatError(
                path, f"the lengths look like metres, not feet: {measured}; US-101 cars are "
                f"about 15 ft (4.6 m) long and 6 ft (1.8 m) wide and its lanes about 12 ft "
                f"(3.7 m) wide, and NGSIM files are in feet: convert the lengths and "
                f"positions to feet (divide by 0.3048) or use the original file")
