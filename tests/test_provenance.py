"""Where a result came from: the command line as a user would retype it."""

from __future__ import annotations

import sys

import pytest

from socialdrive.provenance import command_line


@pytest.mark.parametrize(("argv0", "shown"), [
    ("/work/.venv/bin/socialdrive", "socialdrive"),
    ("/x/src/socialdrive/cli/__main__.py", "socialdrive"),  # python -m socialdrive.cli
    ("/usr/bin/other-tool", "other-tool"),
])
def test_the_program_name_is_the_one_a_user_types(monkeypatch, argv0, shown):
    monkeypatch.setattr(sys, "argv", [argv0, "voi", "--config", '{"tv_count": 2}'])
    assert command_line() == shown + " voi --config '{\"tv_count\": 2}'"


def test_the_revision_is_read_once_per_process(monkeypatch):
    """A command that outlives a commit names the revision it started at."""
    import subprocess

    from socialdrive import provenance

    provenance.git_revision.cache_clear()
    first = provenance.git_revision()
    calls = []
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: calls.append(a) or None)
    assert provenance.git_revision() == first and calls == []
    provenance.git_revision.cache_clear()
