"""A CLI call refused as bad input: exit code 2, an `error:` line, no traceback."""

from __future__ import annotations

from typer.testing import CliRunner

from socialdrive.cli import app

runner = CliRunner()


def refused(args: list[str], *needles: str, absent: str) -> str:
    """Run `socialdrive args`; assert it was refused naming every needle and printed no
    `absent` (the sign of work done before the refusal). Returns the output."""
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    assert isinstance(res.exception, SystemExit), res.exception  # no traceback
    assert "error: " in res.output
    for needle in needles:
        assert needle in res.output, (needle, res.output)
    assert absent not in res.output
    return res.output
