"""Turn the package's input errors into a clear CLI message and exit code 2."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import typer


def exits_2_on_bad_input(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Decorate a command: a ValueError (bad input) prints `error: ...` and exits with code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (ValueError, FileNotFoundError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(code=2) from exc

    return wrapper
