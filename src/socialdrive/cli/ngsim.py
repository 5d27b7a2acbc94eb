"""CLI commands of the ngsim group."""

from socialdrive.cli.apps import app, bench_app  # noqa: F401
