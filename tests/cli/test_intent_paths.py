"""The intent commands refuse bad paths before any work, with exit code 2 and an
`error:` line (an output on an input, two outputs on one file, an output that is a
directory, an input that is a directory)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from socialdrive.intent.synthetic import synthetic_frames
from tests.cli.refusal import refused

runner = CliRunner()


@pytest.fixture
def frames_csv(tmp_path: Path) -> Path:
    p = tmp_path / "frames.csv"
    synthetic_frames(6, 21, separation=1.5, seed=4).to_csv(p, index=False)
    return p


def _refused(args: list[str], *needles: str) -> str:
    return refused(args, *needles, absent="wrote")


def test_fit_out_on_the_frames_is_refused(frames_csv):
    before = frames_csv.read_bytes()
    _refused(["intent", "fit", "--frames", str(frames_csv), "--out", str(frames_csv)],
             f"--out {frames_csv} is the input --frames")
    assert frames_csv.read_bytes() == before


def test_fit_bifxml_beside_out_on_the_frames_is_refused(frames_csv, tmp_path):
    frames = tmp_path / "m.bifxml"  # an odd name, but the input must survive
    shutil.copy(frames_csv, frames)
    before = frames.read_bytes()
    _refused(["intent", "fit", "--frames", str(frames), "--out", str(tmp_path / "m.json")],
             "is the input --frames")
    assert frames.read_bytes() == before
    assert not (tmp_path / "m.json").exists()


def test_fit_out_that_is_a_directory(frames_csv, tmp_path):
    folder = tmp_path / "models"
    folder.mkdir()
    _refused(["intent", "fit", "--frames", str(frames_csv), "--out", str(folder)],
             f"--out {folder} is a directory")
    assert not (tmp_path / "models.bifxml").exists()  # nothing written beside it either


@pytest.mark.parametrize("option", ["--frames", "--test-frames", "--groups"])
def test_evaluate_out_on_an_input_is_refused(frames_csv, tmp_path, option):
    other = tmp_path / "other.csv"
    synthetic_frames(4, 21, separation=1.5, seed=9).to_csv(other, index=False)
    groups = tmp_path / "groups.csv"
    groups.write_text("case_id,g\n" + "".join(f"case{i:03d},a\n" for i in range(4)))
    args = ["intent", "evaluate", "--frames", str(frames_csv), "--test-frames", str(other),
            "--groups", str(groups), "--group-by", "g"]
    target = {"--frames": frames_csv, "--test-frames": other, "--groups": groups}[option]
    before = target.read_bytes()
    _refused([*args, "--out", str(target)], f"--out {target} is the input {option}")
    assert target.read_bytes() == before


def test_evaluate_out_that_is_a_directory(frames_csv, tmp_path):
    _refused(["intent", "evaluate", "--frames", str(frames_csv), "--out", str(tmp_path)],
             f"--out {tmp_path} is a directory")


def test_plot_into_a_folder_holding_an_input_is_refused(frames_csv, tmp_path):
    out = tmp_path / "plots"
    out.mkdir()
    frames = out / "svo_density.png"  # the first file plot writes
    shutil.copy(frames_csv, frames)
    before = frames.read_bytes()
    _refused(["intent", "plot", "--frames", str(frames), "--out", str(out)],
             "is the input --frames")
    assert frames.read_bytes() == before


def test_plot_out_that_is_a_file(frames_csv, tmp_path):
    out = tmp_path / "plots.png"
    out.write_text("x")
    _refused(["intent", "plot", "--frames", str(frames_csv), "--out", str(out)],
             f"--out {out} is a file; give a folder")


def test_record_out_and_cases_on_one_file_are_refused(tmp_path):
    x = tmp_path / "x.csv"
    _refused(["intent", "record", "--episodes", "1", "--backend", "batch", "--out", str(x),
              "--cases", str(x)], "are the same file")
    assert not x.exists()


@pytest.mark.parametrize("what", ["frames", "model", "series", "test-frames"])
def test_an_input_that_is_a_directory(frames_csv, tmp_path, what):
    folder = tmp_path / "folder"
    folder.mkdir()
    if what == "frames":
        args = ["intent", "fit", "--frames", str(folder), "--out", str(tmp_path / "m.json")]
    elif what == "test-frames":
        args = ["intent", "evaluate", "--frames", str(frames_csv), "--test-frames", str(folder)]
    elif what == "model":
        args = ["intent", "posterior", "--model", str(folder), "--svo", "45", "--ra", "0",
                "--rv", "0", "--rd", "0"]
    else:
        args = ["intent", "plot", "--frames", str(frames_csv), "--series", str(folder),
                "--out", str(tmp_path / "plots")]
    out = _refused(args, f"{folder}: is a directory")
    assert "not found" not in out
