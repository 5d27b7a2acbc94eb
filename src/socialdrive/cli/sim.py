"""CLI commands of the sim group."""

from socialdrive.cli.apps import app, bench_app  # noqa: F401
