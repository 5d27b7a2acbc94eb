"""CLI commands of the intent group."""

from socialdrive.cli.apps import app, bench_app  # noqa: F401
