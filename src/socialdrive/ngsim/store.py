"""The compact in-memory store the case pipeline works on (one streaming pass, then sort).

Lane-change conflicts need the neighbours' trajectories at the same frames, so the case
pipeline cannot work one vehicle at a time.  Instead :func:`build_store` streams the file
once in chunks (:func:`~socialdrive.ngsim.reader.iter_chunks`) and keeps only the columns
the cases need, as compact arrays:

====================  =========  ========
column                dtype      bytes
====================  =========  ========
recording (code)      int8       1
vehicle_id, frame     int32      4 + 4
lane, v_class         int16      2 + 2
y (longitudinal), v   float64    8 + 8
a, length             float64    8 + 8
preceding             int32      4
space_headway         float32    4
line                  int64      8
segment               int32      4
frame_order           int32      4
====================  =========  ========

That is 69 bytes per row: about 83 MB for the 1.2 M rows of a full US-101 period, plus,
while reading, a few copies of one parsed chunk (18 fields x 8 bytes x 100,000 rows = 15 MB
each at the default chunk size), plus the sort's temporary permutation (8 bytes per row).
The kinematics stay float64, so that the per-frame features equal those computed from
:func:`~socialdrive.ngsim.reader.read_trajectories` exactly (SVO uses frame-to-frame
displacements of about 1 m out of hundreds of metres).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.ngsim.reader import iter_chunks
from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE
from socialdrive.ngsim.validate import (
    ReadStats,
    count_gaps,
    drop_exact_duplicates,
    segment_ids,
)

#: SI columns kept by the store and their compact dtypes (``recording`` is coded separately).
STORE_COLUMNS: dict[str, str] = {
    "vehicle_id": "int32",
    "frame": "int32",
    "lane": "int16",
    "v_class": "int16",
    "y": "float64",
    "v": "float64",
    "a": "float64",
    "length": "float64",
    "preceding": "int32",
    "space_headway": "float32",
    "line": "int64",
}


@dataclass
class TrajectoryStore:
    """All rows of a file as compact arrays sorted by (recording, vehicle, frame).

    Attributes:
        path: the source file.
        recordings: epoch (ms) of frame 0 of each recording period; ``recording`` holds
            indices into it.
        cols: column name -> array (see :data:`STORE_COLUMNS`, plus ``recording`` and
            ``segment``).
        stats: what reading found and repaired.
    """

    path: Path
    recordings: np.ndarray
    cols: dict[str, np.ndarray]
    stats: ReadStats
    _vehicle_rows: dict[tuple[int, int], tuple[int, int]] = field(default_factory=dict)
    _frame_order: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    _frame_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), np.int64))

    def __len__(self) -> int:
        return len(self.cols["frame"])

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays."""
        arrays = [*self.cols.values(), self._frame_order, self._frame_offsets]
        return int(sum(a.nbytes for a in arrays))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.cols[name]

    def vehicle_ids(self) -> list[tuple[int, int]]:
        """(recording code, vehicle id) of every vehicle, in row order."""
        return list(self._vehicle_rows)

    def vehicle_rows(self, recording: int, vehicle_id: int) -> tuple[int, int]:
        """Row range [start, end) of one vehicle, (0, 0) when absent."""
        return self._vehicle_rows.get((recording, vehicle_id), (0, 0))

    def row(self, recording: int, vehicle_id: int, frame: int) -> int | None:
        """Row index of (recording, vehicle, frame), None when absent."""
        lo, hi = self.vehicle_rows(recording, vehicle_id)
        if lo == hi:
            return None
        i = lo + int(np.searchsorted(self.cols["frame"][lo:hi], frame))
        return i if i < hi and int(self.cols["frame"][i]) == frame else None

    def rows_at(self, recording: int, frame: int) -> np.ndarray:
        """Row indices of every vehicle present at one frame of one recording."""
        offsets = self._frame_offsets[recording]
        if frame < 0 or frame + 1 >= len(offsets):
            return np.zeros(0, dtype=np.int32)
        return self._frame_order[offsets[frame]:offsets[frame + 1]]

    def build_indexes(self) -> None:
        """(Re)build the per-vehicle row ranges and the per-frame index."""
        rec, veh, fr = self.cols["recording"], self.cols["vehicle_id"], self.cols["frame"]
        n = len(fr)
        if n:
            starts = np.flatnonzero(np.r_[True, (rec[1:] != rec[:-1]) | (veh[1:] != veh[:-1])])
            ends = np.r_[starts[1:], n]
        else:
            starts = ends = np.zeros(0, dtype=np.int64)
        self._vehicle_rows = {
            (int(r), int(v)): (int(s), int(e))
            for r, v, s, e in zip(rec[starts], veh[starts], starts, ends, strict=True)}
        self._frame_order = np.lexsort((fr, rec)).astype(np.int32)
        n_frames = int(fr.max()) + 2 if n else 1
        self._frame_offsets = np.zeros((len(self.recordings), n_frames), dtype=np.int64)
        for code in range(len(self.recordings)):
            counts = np.bincount(fr[rec == code], minlength=n_frames - 1)
            base = int((rec < code).sum())
            self._frame_offsets[code, 1:] = base + np.cumsum(counts)
            self._frame_offsets[code, 0] = base


def _compact(chunk: pd.DataFrame, codes: dict[int, int]) -> dict[str, np.ndarray]:
    """One SI chunk -> compact arrays; recording epochs mapped to small codes."""
    out = {name: chunk[name].to_numpy().astype(dtype, copy=False)
           for name, dtype in STORE_COLUMNS.items()}
    epochs = chunk["recording"].to_numpy()
    for epoch in np.unique(epochs).tolist():
        codes.setdefault(int(epoch), len(codes))
    lut_keys = np.array(sorted(codes), dtype=np.int64)
    lut_vals = np.array([codes[k] for k in lut_keys.tolist()], dtype=np.int8)
    out["recording"] = lut_vals[np.searchsorted(lut_keys, epochs)]
    return out


def build_store(
    path: str | Path,
    *,
    chunksize: int = DEFAULT_CHUNKSIZE,
    progress: bool | None = False,
    on_chunk: Callable[[int], None] | None = None,
) -> TrajectoryStore:
    """Stream an NGSIM file once and build the compact, sorted, checked store.

    Repairs as in :mod:`socialdrive.ngsim.validate`: exact duplicates dropped, frame gaps
    split trajectories into segments (``segment`` column).

    Raises:
        NgsimFormatError: bad input (file, line or vehicle named).
    """
    path = Path(path)
    stats = ReadStats()
    codes: dict[int, int] = {}
    parts: list[dict[str, np.ndarray]] = []
    for chunk in iter_chunks(path, columns=tuple(STORE_COLUMNS), chunksize=chunksize,
                             progress=progress, stats=stats):
        parts.append(_compact(chunk, codes))
        if on_chunk is not None:
            on_chunk(len(chunk))
    names = (*STORE_COLUMNS, "recording")
    cols: dict[str, np.ndarray] = {}
    for name in names:
        dtype = np.int8 if name == "recording" else np.dtype(STORE_COLUMNS[name])
        cols[name] = (np.concatenate([p.pop(name) for p in parts]) if parts
                      else np.zeros(0, dtype=dtype))
    # Codes in order of epoch, so recording 0 is the earliest period.
    epochs = np.array(sorted(codes), dtype=np.int64)
    remap = np.zeros(max(len(codes), 1), dtype=np.int8)
    for new, epoch in enumerate(epochs.tolist()):
        remap[codes[epoch]] = new
    cols["recording"] = remap[cols["recording"]] if len(cols["recording"]) else cols["recording"]
    order = np.lexsort((cols["line"], cols["frame"], cols["vehicle_id"], cols["recording"]))
    for name in names:
        cols[name] = cols[name][order]
    del order
    compared = {k: v for k, v in cols.items() if k != "line"}
    keep = drop_exact_duplicates(compared, cols["line"], path, stats)
    if not keep.all():
        cols = {k: v[keep] for k, v in cols.items()}
    cols["segment"] = segment_ids(cols["recording"], cols["vehicle_id"], cols["frame"])
    stats.frame_gaps += count_gaps(cols["recording"], cols["vehicle_id"], cols["segment"])
    store = TrajectoryStore(path=path, recordings=epochs, cols=cols, stats=stats)
    store.build_indexes()
    return store
