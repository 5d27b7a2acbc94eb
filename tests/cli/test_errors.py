"""The CLI's error edge: bad input and file errors exit 2 with `error:`, Ctrl-C exits 130."""

from __future__ import annotations

import errno

import typer
from typer.testing import CliRunner

from socialdrive.cli.errors import exits_2_on_bad_input


def _app(exc: BaseException) -> typer.Typer:
    app = typer.Typer()

    @app.command()
    @exits_2_on_bad_input
    def run() -> None:
        raise exc

    return app


def test_value_error_exits_2_with_its_message():
    r = CliRunner().invoke(_app(ValueError("--k 0: allowed 1..1000")), [])
    assert r.exit_code == 2 and r.stderr.strip() == "error: --k 0: allowed 1..1000"


def test_os_error_names_the_file():
    exc = OSError(errno.ENOSPC, "No space left on device", "/x/out.csv")
    r = CliRunner().invoke(_app(exc), [])
    assert r.exit_code == 2 and r.stderr.strip() == "error: /x/out.csv: No space left on device"


def test_ctrl_c_exits_130_without_a_traceback():
    r = CliRunner().invoke(_app(KeyboardInterrupt()), [])
    assert r.exit_code == 130 and r.stderr.startswith("interrupted: ")
    assert "Traceback" not in r.output
