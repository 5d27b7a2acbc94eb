"""The learning pipeline: a run's environments, its training loop, its evaluation, the run folder
it writes, and the executors that run many of them (docs/runs.md)."""
