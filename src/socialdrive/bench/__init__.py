"""Benchmarks, each printing ratios measured in one run (`socialdrive bench ...`, docs/cli.md)."""
