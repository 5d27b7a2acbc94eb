"""What reading reports is right: the kept-row count after duplicates are dropped,
where a compressed file is cut, and plain numbers (never ``np.float64(...)``) in errors."""

from __future__ import annotations

import gzip
import re
import zlib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.ngsim.errors import NgsimFormatError
from socialdrive.ngsim.pipeline import run_pipeline
from socialdrive.ngsim.reader import read_trajectories
from socialdrive.ngsim.validate import ReadStats
from tests.ngsim.scenes import basic_scene, lines_of

runner = CliRunner()
SCENE = basic_scene()
LINES = lines_of(SCENE)  # LINES[0] is the header (line 1); LINES[k] is line k + 1


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def _set_field(line: str, index: int, value: str) -> str:
    fields = line.split(",")
    fields[index] = value
    return ",".join(fields)


@pytest.fixture
def dup_file(tmp_path: Path) -> Path:
    # rows on lines 120 and 300 appear 2 and 1 extra times: 606 data lines, 603 distinct
    lines = LINES[:120] + [LINES[119], LINES[119]] + LINES[120:300] + [LINES[299]] + LINES[300:]
    return _write(tmp_path / "dup.csv", lines)


def test_summary_counts_the_rows_kept_after_dropping_duplicates(dup_file):
    n_data, n_kept = len(LINES) - 1 + 3, len(SCENE)  # by hand: 606 lines, 603 distinct rows
    want = f"{n_kept} rows kept of {n_data} data lines"
    stats = ReadStats()
    frame = read_trajectories(dup_file, stats=stats)
    assert len(frame) == n_kept and stats.duplicates_dropped == 3
    assert want in stats.summary()
    assert stats.kept_rows == n_kept
    assert want in run_pipeline(dup_file).summary()
    res = runner.invoke(app, ["ngsim", "info", str(dup_file)])
    assert res.exit_code == 0, res.output
    assert want in res.output and "3 exact duplicate rows dropped" in res.output


def test_a_cut_gzip_names_the_last_intact_line(ngsim_sample, tmp_path):
    data = ngsim_sample.read_bytes()
    cut = data[: len(data) // 2]
    path = tmp_path / "cut.csv.gz"
    path.write_bytes(cut)
    # independent reference: zlib decompresses the cut stream as far as it goes
    intact = zlib.decompressobj(wbits=31).decompress(cut).count(b"\n")
    with pytest.raises(NgsimFormatError) as info:
        run_pipeline(path)
    message = str(info.value)
    assert "the gzip data is truncated or corrupt" in message
    line = int(re.search(r"decompression failed after line (\d+) ", message).group(1))
    # at most one 64 KB read (< 1000 lines of ~90 bytes) before the cut, never after it
    assert intact - 1000 < line <= intact, (line, intact)
    assert f"{len(cut)} of {len(cut)} compressed bytes read" in message


def test_a_corrupt_gzip_is_named_corrupt(tmp_path):
    data = bytearray(gzip.compress(("\n".join(LINES) + "\n").encode()))
    data[-8] ^= 0xFF  # the CRC of the member: the data decompresses, the check fails
    path = tmp_path / "crc.csv.gz"
    path.write_bytes(bytes(data))
    with pytest.raises(NgsimFormatError) as info:
        run_pipeline(path)
    message = str(info.value)
    assert "the gzip data is truncated or corrupt: decompression failed" in message
    assert "CRC check failed" in message and "re-download" in message


@pytest.mark.parametrize(("row", "field", "value", "plain"), [
    (10, 0, "10.5", "10.5 is not an integer"),      # Vehicle_ID
    (12, 13, "-1", "-1 is negative"),              # Lane_ID
    (14, 13, "-2.0", "-2 is negative"),            # Lane_ID written as a float
    (16, 5, "inf", "inf is not finite"),           # Local_Y
    (18, 1, "40000000", "40000000 exceeds 33554431"),  # Frame_ID
])
def test_cell_errors_show_plain_numbers(tmp_path, row, field, value, plain):
    lines = list(LINES)
    lines[row] = _set_field(lines[row], field, value)
    with pytest.raises(NgsimFormatError) as info:
        run_pipeline(_write(tmp_path / "bad.csv", lines))
    message = str(info.value)
    assert "np." not in message and plain in message, message


def test_conflicting_duplicate_shows_plain_numbers(tmp_path):
    copy = _set_field(LINES[119], 11, "51.5")  # v_Vel 50 -> 51.5 ft/s in the copy
    lines = LINES[:120] + [copy] + LINES[120:]
    with pytest.raises(NgsimFormatError, match="appears twice") as info:
        run_pipeline(_write(tmp_path / "dup.csv", lines))
    message = str(info.value)
    assert "np." not in message
    assert f"different v ({50 * 0.3048!r} at line 120, {51.5 * 0.3048!r} at line 121)" \
        in message, message


def test_a_cut_zip_is_an_error_not_a_traceback(tmp_path):
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("us101.csv", "\n".join(LINES) + "\n")
    data = buf.getvalue()
    path = tmp_path / "cut.zip"
    path.write_bytes(data[: len(data) // 2])  # the central directory (at the end) is gone
    with pytest.raises(NgsimFormatError, match="the zip archive is truncated or corrupt"):
        run_pipeline(path)
    res = runner.invoke(app, ["ngsim", "info", str(path)])
    assert res.exit_code == 2 and isinstance(res.exception, SystemExit)
    assert f"error: {path}: the zip archive is truncated or corrupt" in res.output
