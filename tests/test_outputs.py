"""Output paths are checked before any work (socialdrive.outputs) and written atomically."""

from __future__ import annotations

import os

import pytest

from socialdrive.atomic import atomic_write
from socialdrive.outputs import check_outputs


def test_an_output_that_is_an_input_is_refused(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("x")
    with pytest.raises(ValueError, match=r"--out .*a\.csv is the input PATH"):
        check_outputs({"--out": a}, {"PATH": a})
    with pytest.raises(ValueError, match="is the input"):  # another spelling of the same path
        check_outputs({"--out": tmp_path / "." / "a.csv"}, {"PATH": a})
    os.symlink(a, tmp_path / "link.csv")
    with pytest.raises(ValueError, match="is the input"):
        check_outputs({"--out": tmp_path / "link.csv"}, {"PATH": a})
    os.link(a, tmp_path / "hard.csv")
    with pytest.raises(ValueError, match="is the input"):
        check_outputs({"--out": tmp_path / "hard.csv"}, {"PATH": a})


def test_two_outputs_on_one_path_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"--frames .* and --out .* are the same file"):
        check_outputs({"--out": tmp_path / "o.csv", "--frames": tmp_path / "o.csv"})


def test_an_output_that_is_a_directory_is_refused(tmp_path):
    with pytest.raises(ValueError, match=r"--out .* is a directory"):
        check_outputs({"--out": tmp_path})


def test_distinct_new_outputs_pass(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("x")
    check_outputs({"--out": tmp_path / "n.csv", "--frames": None, "--x": tmp_path / "m.csv"},
                  {"PATH": a, "--model": None})


def test_a_failed_write_keeps_the_old_file_and_names_the_path(tmp_path):
    target = tmp_path / "r.txt"
    target.write_text("old")

    def write(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(ValueError, match=r"cannot write .*r\.txt: No space left on device"):
        atomic_write(target, write)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]  # no temporary file left


def test_a_set_of_files_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    from socialdrive.atomic import atomic_write_files

    a, b, stale = tmp_path / "a.md", tmp_path / "b.png", tmp_path / "c.csv"
    for p in (a, b, stale):
        p.write_text("old")
    real = os.fdopen
    calls = []

    def full_disk_on_the_second(fd, mode):
        calls.append(fd)
        if len(calls) == 2:
            os.close(fd)
            raise OSError(28, "No space left on device")
        return real(fd, mode)

    monkeypatch.setattr(os, "fdopen", full_disk_on_the_second)
    with pytest.raises(ValueError, match=r"cannot write .*b\.png: No space left on device; "
                                         r"nothing was written"):
        atomic_write_files({a: "new", b: b"new"}, remove=[stale])
    assert [p.read_text() for p in (a, b, stale)] == ["old"] * 3  # a not moved in before b
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.md", "b.png", "c.csv"]
    monkeypatch.setattr(os, "fdopen", real)
    assert atomic_write_files({a: "new", b: b"new"}, remove=[stale]) == [a, b]
    assert (a.read_text(), b.read_bytes(), stale.exists()) == ("new", b"new", False)
