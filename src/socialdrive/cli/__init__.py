"""The `socialdrive` command. Thin: every command parses its options and calls the package.

Each command group lives in its own module and registers on the apps of `apps.py`.
"""

import typer

from socialdrive.cli import experiments as _experiments  # noqa: F401  (registers commands)
from socialdrive.cli import intent as _intent  # noqa: F401
from socialdrive.cli import ngsim as _ngsim  # noqa: F401
from socialdrive.cli import sim as _sim  # noqa: F401
from socialdrive.cli import voi as _voi  # noqa: F401
from socialdrive.cli.apps import app


def _print_version(value: bool) -> None:
    if value:
        from socialdrive import __version__

        typer.echo(f"socialdrive {__version__}")
        raise typer.Exit()


@app.callback()
def _options(version: bool = typer.Option(
        False, "--version", is_eager=True, callback=_print_version,
        help="print the version and exit")) -> None:
    """socialdrive: yielding-intention inference and socially-aware lane changes (DQN-YI)."""


def main() -> None:
    from socialdrive.provenance import git_revision

    git_revision()  # read once, now: a result names the revision that ran, not the one at its end
    app()


__all__ = ["app", "main"]
