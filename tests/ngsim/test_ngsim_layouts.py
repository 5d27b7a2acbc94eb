"""The three layouts (and compressions) read to identical SI frames (real sample rows)."""

from __future__ import annotations

import bz2
import gzip
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from socialdrive.ngsim.columns import COMBINED_EXTRA_COLUMNS, NATIVE_COLUMNS
from socialdrive.ngsim.layouts import detect_layout
from socialdrive.ngsim.reader import iter_chunks, iter_vehicles, read_trajectories

# The combined public CSV's column order: the extra columns sit between Lane_ID and
# Preceding, Location is last, and v_length is spelled in lower case.
COMBINED_ORDER = (
    *NATIVE_COLUMNS[:14], *COMBINED_EXTRA_COLUMNS[:6], *NATIVE_COLUMNS[14:], "Location")


def _native_txt(rows: list[list[str]], path: Path) -> Path:
    """The original per-period .txt: no header, runs of spaces, leading spaces."""
    path.write_text("".join("   " + "  ".join(f.rjust(8) for f in r) + "  \r\n" for r in rows))
    return path


def _csv(header: list[str], rows: list[list[str]], path: Path) -> str:
    text = ",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows)
    path.write_text(text)
    return text


def _combined(header: list[str], rows: list[list[str]], path: Path) -> Path:
    """25 columns; every us-101 row followed by an i-80 row with the same key, other values."""
    pos = {name: i for i, name in enumerate(header)}
    out = [",".join("v_length" if c == "v_Length" else c for c in COMBINED_ORDER)]
    for k, r in enumerate(rows):
        extra = {"O_Zone": "", "D_Zone": "", "Int_ID": "", "Section_ID": "", "Direction": "",
                 "Movement": "", "Location": ("US-101 " if k % 7 == 0 else "us-101")}
        out.append(",".join(r[pos[c]] if c in pos else extra[c] for c in COMBINED_ORDER))
        other = {**extra, "Location": "i-80", "Direction": "2"}
        fake = [f if i not in (pos["Local_Y"], pos["v_Vel"]) else "9.5" for i, f in enumerate(r)]
        out.append(",".join(fake[pos[c]] if c in pos else other[c] for c in COMBINED_ORDER))
    path.write_text("\n".join(out) + "\n")
    return path


@pytest.fixture(scope="module")
def reference(sample_fields, tmp_path_factory) -> pd.DataFrame:
    header, rows = sample_fields
    path = tmp_path_factory.mktemp("ref") / "plain.csv"
    _csv(header, rows, path)
    return read_trajectories(path)


def _same_si(frame: pd.DataFrame, reference: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(frame.drop(columns="line"), reference.drop(columns="line"))


def test_reference_is_the_sample_subset(reference, sample_fields):
    _, rows = sample_fields
    assert len(reference) == len(rows) > 3000
    assert reference["vehicle_id"].nunique() == len({r[0] for r in rows})
    assert reference["line"].tolist() == list(range(2, len(rows) + 2))


def test_native_txt_layout(sample_fields, reference, tmp_path):
    _, rows = sample_fields
    path = _native_txt(rows, tmp_path / "trajectories-0750am-0805am.txt")
    assert detect_layout(path).name == "native"
    frame = read_trajectories(path)
    _same_si(frame, reference)
    assert frame["line"].tolist() == list(range(1, len(rows) + 1))


def test_csv_layout_any_column_order_and_case(sample_fields, reference, tmp_path):
    header, rows = sample_fields
    order = list(reversed(range(len(header))))
    path = tmp_path / "shuffled.csv"
    _csv([header[i].upper() for i in order], [[r[i] for i in order] for r in rows], path)
    assert detect_layout(path).name == "csv"
    _same_si(read_trajectories(path), reference)


@pytest.mark.parametrize("kind", ["gzip", "bz2", "zip"])
def test_compressed_csv(sample_fields, reference, tmp_path, kind):
    header, rows = sample_fields
    text = _csv(header, rows, tmp_path / "plain.csv").encode()
    path = tmp_path / "compressed.data"  # no telling extension: detected from the bytes
    if kind == "gzip":
        path.write_bytes(gzip.compress(text))
    elif kind == "bz2":
        path.write_bytes(bz2.compress(text))
    else:
        with zipfile.ZipFile(path, "w") as zf:
            zf.writestr("inner.csv", text)
    assert detect_layout(path).compression == kind
    _same_si(read_trajectories(path), reference)


def test_combined_layout_keeps_only_us101(sample_fields, reference, tmp_path):
    header, rows = sample_fields
    path = _combined(header, rows, tmp_path / "combined.csv")
    layout = detect_layout(path)
    assert layout.name == "combined" and layout.n_fields == 25
    frame = read_trajectories(path)
    _same_si(frame, reference)
    # us-101 rows are the even data lines 2, 4, ... (the i-80 copies sit in between).
    assert frame["line"].tolist() == list(range(2, 2 * len(rows) + 1, 2))


def test_chunked_reading_equals_whole(sample_fields, reference, tmp_path):
    header, rows = sample_fields
    path = tmp_path / "plain.csv"
    _csv(header, rows, path)
    chunks = list(iter_chunks(path, chunksize=1000))
    assert len(chunks) == -(-len(rows) // 1000)
    _same_si(pd.concat(chunks, ignore_index=True), reference.drop(columns="segment"))
    vehicles = list(iter_vehicles(path, chunksize=777))
    assert [int(v["vehicle_id"].iloc[0]) for v in vehicles] == sorted({int(r[0]) for r in rows})
    _same_si(pd.concat(vehicles, ignore_index=True), reference)
