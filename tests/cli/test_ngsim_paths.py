"""`ngsim cases` / `ngsim info` refuse bad paths before any work, with exit code 2
and an `error:` line (an output on an input, two outputs on one file, an output that is a
directory, an input that is a directory)."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from tests.cli.refusal import refused
from tests.ngsim.scenes import basic_scene, write_csv

runner = CliRunner()


@pytest.fixture
def scene_csv(tmp_path: Path) -> Path:
    return write_csv(basic_scene(), tmp_path / "data.csv")


def _refused(args: list[str], *needles: str) -> str:
    return refused(args, *needles, absent="cases:")


@pytest.mark.parametrize("option", ["--out", "--frames", "--rejected"])
def test_an_output_on_the_input_is_refused_and_the_input_kept(scene_csv, tmp_path, option):
    before = scene_csv.read_bytes()
    args = ["ngsim", "cases", str(scene_csv), "--out", str(tmp_path / "cases.csv")]
    if option == "--out":
        args = ["ngsim", "cases", str(scene_csv), "--out", str(scene_csv)]
    else:
        args += [option, str(scene_csv)]
    _refused(args, f"{option} {scene_csv} is the input PATH")
    assert scene_csv.read_bytes() == before


def test_the_same_input_spelled_differently_is_refused(scene_csv, tmp_path):
    other = tmp_path / "sub" / ".." / "data.csv"
    (tmp_path / "sub").mkdir()
    _refused(["ngsim", "cases", str(scene_csv), "--out", str(other)], "is the input PATH")


def test_two_outputs_on_one_file_are_refused(scene_csv, tmp_path):
    x = tmp_path / "x.csv"
    _refused(["ngsim", "cases", str(scene_csv), "--out", str(x), "--frames", str(x)],
             "are the same file")
    assert not x.exists()
    _refused(["ngsim", "cases", str(scene_csv), "--out", str(x), "--rejected", str(x)],
             "are the same file")


@pytest.mark.parametrize("option", ["--out", "--frames", "--rejected"])
def test_an_output_that_is_a_directory_is_refused(scene_csv, tmp_path, option):
    folder = tmp_path / "folder"
    folder.mkdir()
    args = ["ngsim", "cases", str(scene_csv), "--out", str(tmp_path / "c.csv")]
    args = (["ngsim", "cases", str(scene_csv), "--out", str(folder)] if option == "--out"
            else [*args, option, str(folder)])
    _refused(args, f"{option} {folder} is a directory")
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("command", ["cases", "info"])
def test_an_input_that_is_a_directory(tmp_path, command):
    folder = tmp_path / "ngsim"
    folder.mkdir()
    args = ["ngsim", command, str(folder)]
    if command == "cases":
        args += ["--out", str(tmp_path / "c.csv")]
    out = _refused(args, f"{folder}: is a directory")
    assert "no such file" not in out
