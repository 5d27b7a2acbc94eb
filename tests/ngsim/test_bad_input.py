"""Bad input: a clear NgsimFormatError naming file and line (or vehicle), or a documented
repair (exact duplicates dropped, blank lines skipped, frame gaps split trajectories)."""

from __future__ import annotations

import bz2
import gzip
import lzma
import re
from pathlib import Path

import pandas as pd
import pytest

from socialdrive.ngsim.errors import NgsimFormatError
from socialdrive.ngsim.pipeline import run_pipeline
from socialdrive.ngsim.reader import iter_vehicles, read_trajectories
from socialdrive.ngsim.validate import ReadStats
from tests.ngsim.scenes import basic_scene, lines_of, write_csv

SCENE = basic_scene()
LINES = lines_of(SCENE)  # LINES[0] is the header (line 1); LINES[k] is line k + 1


def _write(path: Path, lines: list[str], *, final_newline: bool = True) -> Path:
    path.write_text("\n".join(lines) + ("\n" if final_newline else ""))
    return path


def _set_field(line: str, index: int, value: str) -> str:
    fields = line.split(",")
    fields[index] = value
    return ",".join(fields)


def _error(path: Path, *patterns: str) -> NgsimFormatError:
    with pytest.raises(NgsimFormatError) as info:
        run_pipeline(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    for pattern in patterns:
        assert re.search(pattern, message), (pattern, message)
    assert isinstance(info.value, ValueError)
    return info.value


def test_the_clean_scene_gives_one_case(tmp_path):
    result = run_pipeline(_write(tmp_path / "ok.csv", LINES))
    assert result.counts() == {"cases": 1, "yielding": 1, "passing": 0}


def test_missing_column(tmp_path):
    header = LINES[0].replace(",Lane_ID", "")
    lines = [header] + [_set_field(x, 13, "DROP").replace(",DROP", "") for x in LINES[1:]]
    err = _error(_write(tmp_path / "missing.csv", lines), r"line 1:", r"Lane_ID")
    assert err.line == 1


def test_non_numeric_cell(tmp_path):
    lines = list(LINES)
    lines[57] = _set_field(lines[57], 5, "12.3ft")  # Local_Y of data row on line 58
    err = _error(_write(tmp_path / "text.csv", lines), r"line 58", r"Local_Y", r"12\.3ft")
    assert (err.line, err.column) == (58, "Local_Y")


@pytest.mark.parametrize("cell", ["", "NaN", "nan", "NA"])
def test_missing_value(tmp_path, cell):
    lines = list(LINES)
    lines[300] = _set_field(lines[300], 11, cell)  # v_Vel on line 301
    _error(_write(tmp_path / "nan.csv", lines), r"line 301", r"v_Vel", r"missing value")


def test_earliest_problem_is_reported(tmp_path):
    lines = list(LINES)
    lines[400] = _set_field(lines[400], 4, "x")
    lines[200] = _set_field(lines[200], 12, "")
    _error(_write(tmp_path / "two.csv", lines), r"line 201", r"v_Acc")


def test_non_integer_id_and_negative_lane(tmp_path):
    lines = list(LINES)
    lines[10] = _set_field(lines[10], 0, "10.5")
    _error(_write(tmp_path / "float_id.csv", lines), r"line 11", r"Vehicle_ID", "integer")
    lines = list(LINES)
    lines[12] = _set_field(lines[12], 13, "-1")
    _error(_write(tmp_path / "neg.csv", lines), r"line 13", r"Lane_ID", "negative")


def test_exact_duplicate_rows_are_dropped(tmp_path):
    lines = LINES[:120] + [LINES[119], LINES[119]] + LINES[120:]
    stats = ReadStats()
    frame = read_trajectories(_write(tmp_path / "dup.csv", lines), stats=stats)
    assert stats.duplicates_dropped == 2
    assert len(frame) == len(SCENE)
    assert run_pipeline(tmp_path / "dup.csv").counts()["cases"] == 1


def test_conflicting_duplicate_rows(tmp_path):
    copy = _set_field(LINES[119], 5, "1234.5")
    lines = LINES[:120] + [copy] + LINES[120:]
    vid, frame = LINES[119].split(",")[:2]
    err = _error(_write(tmp_path / "dup.csv", lines), rf"vehicle {vid}",
                 rf"frame {frame} appears twice", r"line 120", r"line 121")
    assert err.vehicle_id == int(vid)
    with pytest.raises(NgsimFormatError, match="appears twice"):
        list(iter_vehicles(tmp_path / "dup.csv"))


def test_file_that_ends_mid_line(tmp_path):
    last = len(LINES)
    # Cut inside the last number: every field still parses, only the missing newline tells.
    text = "\n".join(LINES)[:-1]
    path = tmp_path / "cut.csv"
    path.write_text(text)
    _error(path, rf"line {last}", r"ends mid-line")
    # Cut in the middle of the row (fields missing), also when compressed.
    gz = tmp_path / "cut.csv.gz"
    gz.write_bytes(gzip.compress(("\n".join(LINES)[:-40]).encode()))
    _error(gz, rf"line {last}", r"ends mid-line")


@pytest.mark.parametrize("compress", [gzip.compress, bz2.compress, lzma.compress],
                         ids=["gzip", "bz2", "xz"])
def test_truncated_compressed_stream(tmp_path, compress):
    data = compress(("\n".join(LINES) + "\n").encode())
    path = tmp_path / "broken.csv.z"
    path.write_bytes(data[: len(data) // 2])
    err = _error(path, r"data is truncated or corrupt", r"re-download")
    assert "after line 1:" not in str(err) and "line 1:" not in str(err)


def test_a_complete_file_without_final_newline_is_still_refused(tmp_path):
    # We cannot tell a complete last row from a cut one; the message says how to fix it.
    _error(_write(tmp_path / "nonl.csv", LINES, final_newline=False), "add the newline")


def test_extra_field_and_headerless_wrong_width(tmp_path):
    lines = list(LINES)
    lines[30] += ",7"
    _error(_write(tmp_path / "extra.csv", lines), r"line 31", r"Expected 18 fields")
    txt = [x.replace(",", " ") for x in LINES[1:]]
    txt[0] = " ".join(txt[0].split()[:17])
    _error(_write(tmp_path / "short.txt", txt), r"line 1", r"17 fields")


def test_blank_lines_are_skipped_and_counted(tmp_path):
    lines = LINES[:50] + ["", "   "] + LINES[50:]
    lines[70] = _set_field(lines[70], 4, "bad")  # line 71 (data row 68, after 2 blanks)
    _error(_write(tmp_path / "blank_bad.csv", lines), r"line 71:")
    lines = LINES[:50] + ["", ""] + LINES[50:]
    stats = ReadStats()
    frame = read_trajectories(_write(tmp_path / "blank.csv", lines), stats=stats)
    assert stats.blank_lines == 2 and len(frame) == len(SCENE)
    assert frame["line"].max() == len(lines)


def test_frame_gap_inside_the_window_drops_the_case(tmp_path):
    ego = SCENE[SCENE.Vehicle_ID == 10]
    gap = ego[(ego.Frame_ID >= 210) & (ego.Frame_ID < 213)].index
    path = write_csv(SCENE.drop(index=gap), tmp_path / "gap.csv")
    result = run_pipeline(path)
    assert result.stats.frame_gaps == 1
    assert result.counts()["cases"] == 0  # lane change at 200, window 170..230 has the gap
    vehicle = next(v for v in iter_vehicles(path) if v["vehicle_id"].iloc[0] == 10)
    assert sorted(set(vehicle["segment"])) == [0, 1]
    assert vehicle.loc[vehicle.frame == 209, "segment"].item() == 0
    assert vehicle.loc[vehicle.frame == 213, "segment"].item() == 1


def test_frame_gap_outside_the_window_keeps_the_case(tmp_path):
    ego = SCENE[SCENE.Vehicle_ID == 10]
    gap = ego[(ego.Frame_ID >= 280) & (ego.Frame_ID < 285)].index
    result = run_pipeline(write_csv(SCENE.drop(index=gap), tmp_path / "gap.csv"))
    assert result.stats.frame_gaps == 1
    assert result.cases[["ego_id", "conflict_id", "lc_frame"]].values.tolist() == [[10, 12, 200]]


def test_vehicle_rows_not_contiguous(tmp_path):
    # Move the last row of vehicle 10 to the end of the file: iter_vehicles refuses ...
    lines = list(LINES)
    moved = lines.pop(201)
    lines.append(moved)
    path = _write(tmp_path / "unsorted.csv", lines)
    with pytest.raises(NgsimFormatError, match=r"line \d+: vehicle 10: .*not contiguous"):
        list(iter_vehicles(path))
    # ... while the case pipeline, which sorts in memory, is unaffected.
    assert run_pipeline(path).counts()["cases"] == 1


def test_inconsistent_global_time(tmp_path):
    frame = SCENE.copy()
    frame["Global_Time"] = frame["Global_Time"] + (frame.index % 40) * 7
    path = write_csv(frame, tmp_path / "time.csv")
    _error(path, r"Global_Time", r"disagree")


def test_empty_and_header_only_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    _error(empty, "empty")
    header_only = _write(tmp_path / "header.csv", LINES[:1])
    assert run_pipeline(header_only).counts() == {"cases": 0, "yielding": 0, "passing": 0}
    assert len(read_trajectories(header_only)) == 0


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        run_pipeline(Path("/nonexistent/us101.csv"))


def test_read_trajectories_columns_subset(tmp_path):
    frame = read_trajectories(_write(tmp_path / "ok.csv", LINES), columns=("y", "v"))
    assert list(frame.columns) == ["recording", "vehicle_id", "frame", "y", "v", "line",
                                   "segment"]
    assert isinstance(frame, pd.DataFrame)
