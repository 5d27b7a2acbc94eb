"""Stream NGSIM trajectory files into SI DataFrames, in chunks of bounded size.

Three entry points, from lowest to highest level:

* :func:`iter_chunks` yields checked SI chunks in file order (memory: one chunk).
* :func:`iter_vehicles` yields one vehicle's whole trajectory at a time (memory: one chunk
  plus one vehicle); the file must be grouped by vehicle, as the public per-period files
  are (sorted by Vehicle_ID, then Frame_ID).
* :func:`read_trajectories` reads a whole file into one sorted SI DataFrame (for small
  files and tests; the case pipeline uses the compact store of :mod:`.store` instead).

See :mod:`socialdrive.ngsim.columns` for the SI columns and axes and
:mod:`socialdrive.ngsim.validate` for the checks and repairs.
"""

from __future__ import annotations

import lzma
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from socialdrive.ngsim.columns import US101_LOCATION, native_columns_for, to_si
from socialdrive.ngsim.errors import NgsimFormatError
from socialdrive.ngsim.layouts import Layout, OpenedFile, detect_layout, open_ngsim
from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE
from socialdrive.ngsim.validate import (
    Plausibility,
    ReadStats,
    check_native_chunk,
    check_recordings,
    count_gaps,
    drop_exact_duplicates,
    segment_ids,
    segment_within_vehicle,
    sort_by_key,
)
from socialdrive.progress import Progress

_KEY_COLUMNS = ("recording", "vehicle_id", "frame", "line")

T = TypeVar("T")


def _lookahead(items: Iterator[T]) -> Iterator[tuple[T, bool]]:
    """Yield (item, is_last); fetching one item ahead."""
    try:
        current = next(items)
    except StopIteration:
        return
    for following in items:
        yield current, False
        current = following
    yield current, True


def _raw_chunks(
    opened: OpenedFile, layout: Layout, path: Path, chunksize: int
) -> Iterator[pd.DataFrame]:
    """pandas chunks of all fields (columns 0..n-1), errors rephrased with the file name."""
    dtype: dict[int, Any] = {}
    if layout.location_pos is not None:
        dtype[layout.location_pos] = str
    try:
        reader = pd.read_csv(
            opened.text, sep=layout.sep, header=None, names=list(range(layout.n_fields)),
            index_col=False, skiprows=layout.header_lines, skip_blank_lines=False,
            chunksize=chunksize, dtype=dtype, engine="c")
        with reader:
            yield from reader
    except pd.errors.EmptyDataError:
        return
    except pd.errors.ParserError as exc:
        raise NgsimFormatError(path, f"malformed row: {exc}") from exc
    except (EOFError, OSError, zlib.error, lzma.LZMAError, zipfile.BadZipFile) as exc:
        raise NgsimFormatError(path, opened.corrupt_message(layout.compression, exc)) from exc


def _blank_text_to_nan(raw: pd.DataFrame) -> pd.DataFrame:
    """Whitespace-only cells (e.g. a line of spaces in a CSV) count as empty."""
    for col in raw.columns:
        if not pd.api.types.is_numeric_dtype(raw[col]):
            text = raw[col].astype("string").str.strip()
            raw[col] = raw[col].where((text != "").fillna(False).to_numpy(dtype=bool), np.nan)
    return raw


def _check_chunk(
    raw: pd.DataFrame, first_line: int, layout: Layout, natives: tuple[str, ...],
    si_columns: tuple[str, ...] | None, path: Path, stats: ReadStats,
    plausibility: Plausibility,
) -> pd.DataFrame:
    """Blank lines and other locations out, cells checked, SI columns built."""
    raw = _blank_text_to_nan(raw)
    raw = raw.assign(line=np.arange(first_line, first_line + len(raw), dtype=np.int64))
    blank = raw.drop(columns="line").isna().all(axis=1).to_numpy()
    stats.blank_lines += int(blank.sum())
    stats.data_lines += int((~blank).sum())
    keep = ~blank
    if layout.location_pos is not None:
        location = raw[layout.location_pos].astype("string").str.strip().str.lower()
        at_us101 = (location == US101_LOCATION).fillna(False).to_numpy(dtype=bool)
        stats.other_location_rows += int((keep & ~at_us101).sum())
        keep &= at_us101
    raw = raw.loc[keep]
    native = pd.DataFrame({name: raw[layout.positions[name]] for name in natives})
    native["line"] = raw["line"]
    checked = check_native_chunk(native, natives, path)
    plausibility.add(checked, stats)
    si = to_si(checked, si_columns)
    check_recordings(si["recording"].to_numpy(), si["line"].to_numpy(), stats, path)
    stats.rows += len(si)
    return si


def _progress(path: Path, total: int, progress: bool | None) -> Progress:
    """Progress over the file's bytes on stderr (`socialdrive.progress`); ``None`` shows a bar
    on a terminal only."""
    return Progress(total, f"reading {path.name}", unit="B", unit_scale=True, enabled=progress)


def iter_chunks(
    path: str | Path,
    *,
    columns: tuple[str, ...] | None = None,
    chunksize: int = DEFAULT_CHUNKSIZE,
    progress: bool | None = False,
    stats: ReadStats | None = None,
) -> Iterator[pd.DataFrame]:
    """Yield checked SI chunks of an NGSIM file in file order.

    Args:
        path: any of the three layouts, plain or compressed.
        columns: SI columns to build (None: all of
            :data:`~socialdrive.ngsim.columns.SI_COLUMNS`); ``recording``, ``vehicle_id``,
            ``frame`` and ``line`` are always included.  All 18 native columns are still
            required and checked.
        chunksize: rows per chunk (bounds memory).
        progress: show the progress over the file's bytes (None: a bar on a terminal only).
        stats: filled with counts of what was read and repaired.

    Raises:
        NgsimFormatError: see :mod:`socialdrive.ngsim.validate`.
        FileNotFoundError: no such file.
    """
    path = Path(path)
    layout = detect_layout(path)
    stats = stats if stats is not None else ReadStats()
    stats.path, stats.layout = str(path), layout.name
    if columns is not None:
        columns = tuple(dict.fromkeys((*_KEY_COLUMNS, *columns)))
    natives = native_columns_for(None)
    opened = open_ngsim(path, layout.compression)
    bar = _progress(path, opened.size, progress)
    plausibility = Plausibility()
    rows_before = 0
    try:
        for raw, is_last in _lookahead(_raw_chunks(opened, layout, path, chunksize)):
            first_line = layout.header_lines + rows_before + 1
            rows_before += len(raw)
            if is_last and not opened.ends_with_newline() and raw.iloc[-1].notna().any():
                raise NgsimFormatError(
                    path, "file ends mid-line (no final newline): the last row is "
                    "probably truncated; re-download the file, or add the newline if "
                    "the row is complete", line=layout.header_lines + rows_before)
            chunk = _check_chunk(raw, first_line, layout, natives, columns, path, stats,
                                 plausibility)
            bar.update(opened.position() - bar.done)
            yield chunk
        plausibility.check(path, stats)
    finally:
        bar.close()
        opened.close()


def _dedupe_and_segment(frame: pd.DataFrame, path: Path, stats: ReadStats) -> pd.DataFrame:
    """Sort by key, drop exact duplicate rows, refuse conflicting ones, add ``segment``."""
    frame = sort_by_key(frame)
    values = {c: frame[c].to_numpy() for c in frame.columns if c != "line"}
    keep = drop_exact_duplicates(values, frame["line"].to_numpy(), path, stats)
    if not keep.all():
        frame = frame.loc[keep].reset_index(drop=True)
    rec, veh, fr = (frame[c].to_numpy() for c in ("recording", "vehicle_id", "frame"))
    segment = segment_ids(rec, veh, fr)
    stats.frame_gaps += count_gaps(rec, veh, segment)
    return frame.assign(segment=segment_within_vehicle(rec, veh, segment))


def read_trajectories(
    path: str | Path,
    *,
    columns: tuple[str, ...] | None = None,
    chunksize: int = DEFAULT_CHUNKSIZE,
    progress: bool | None = False,
    stats: ReadStats | None = None,
) -> pd.DataFrame:
    """Read a whole NGSIM file into one SI DataFrame.

    Sorted by (recording, vehicle_id, frame); exact duplicate rows dropped; a ``segment``
    column (int32, 0, 1, ... within each vehicle) numbers the gap-free pieces of each
    trajectory: a new segment starts after every jump in Frame_ID.
    Memory: the whole file (about 170 B per row with all columns).
    """
    path = Path(path)
    stats = stats if stats is not None else ReadStats()
    chunks = list(iter_chunks(path, columns=columns, chunksize=chunksize, progress=progress,
                              stats=stats))
    if not chunks:
        empty = to_si(pd.DataFrame({c: pd.Series(dtype="int64") for c in
                                    (*native_columns_for(None), "line")}), columns)
        return empty.assign(segment=np.zeros(0, dtype=np.int32))
    frame = pd.concat(chunks, ignore_index=True)
    return _dedupe_and_segment(frame, path, stats)


def _finish_vehicle(pieces: list[pd.DataFrame], path: Path, stats: ReadStats) -> pd.DataFrame:
    return _dedupe_and_segment(pd.concat(pieces, ignore_index=True), path, stats)


def iter_vehicles(
    path: str | Path,
    *,
    columns: tuple[str, ...] | None = None,
    chunksize: int = DEFAULT_CHUNKSIZE,
    progress: bool | None = False,
    stats: ReadStats | None = None,
) -> Iterator[pd.DataFrame]:
    """Yield one vehicle's trajectory at a time (one recording period, sorted by frame).

    Each frame has a ``segment`` column (0, 1, ... within the vehicle; a new segment after
    every frame gap).  Memory: one chunk plus one vehicle.

    Raises:
        NgsimFormatError: as :func:`iter_chunks`; also when a vehicle's rows are not
            contiguous in the file (the file is not grouped by vehicle), naming the line
            where the vehicle reappears.
    """
    path = Path(path)
    stats = stats if stats is not None else ReadStats()
    finished: set[tuple[int, int]] = set()
    current: tuple[int, int] | None = None
    pieces: list[pd.DataFrame] = []
    for chunk in iter_chunks(path, columns=columns, chunksize=chunksize, progress=progress,
                             stats=stats):
        rec = chunk["recording"].to_numpy()
        veh = chunk["vehicle_id"].to_numpy()
        starts = np.flatnonzero((rec[1:] != rec[:-1]) | (veh[1:] != veh[:-1])) + 1
        bounds = np.concatenate(([0], starts, [len(chunk)]))
        for lo, hi in zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True):
            key = (int(rec[lo]), int(veh[lo]))
            if key == current:
                pieces.append(chunk.iloc[lo:hi])
                continue
            if current is not None:
                finished.add(current)
                yield _finish_vehicle(pieces, path, stats)
            if key in finished:
                raise NgsimFormatError(
                    path, "rows of this vehicle are not contiguous (the file is not grouped "
                    "by vehicle); read it with read_trajectories or build_store, which sort "
                    "in memory", line=int(chunk["line"].iloc[lo]), vehicle_id=key[1])
            current, pieces = key, [chunk.iloc[lo:hi]]
    if pieces:
        yield _finish_vehicle(pieces, path, stats)
