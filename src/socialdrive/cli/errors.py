"""Turn the package's input errors into a clear CLI message and exit code 2."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import typer


def exits_2_on_bad_input(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Decorate a command: a ValueError (bad input) or an OSError (a file that cannot be read
    or written) prints `error: ...` naming it and exits with code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except ValueError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(code=2) from exc
        except KeyboardInterrupt:  # Ctrl-C: every output is written atomically, so none is half-written
            typer.echo("interrupted: stopped by Ctrl-C; outputs already written are complete, "
                       "the others were not written", err=True)
            raise typer.Exit(code=130) from None
        except OSError as exc:  # a missing file, a permission, a full disk: name the file
            where = f"{exc.filename}: " if exc.filename else ""
            typer.echo(f"error: {where}{exc.strerror or exc}", err=True)
            raise typer.Exit(code=2) from exc

    return wrapper
