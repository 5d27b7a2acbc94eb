"""The typer applications that the command groups register on (no logic here)."""

import typer

app = typer.Typer(
    help="socialdrive: yielding-intention inference and socially-aware lane changes (DQN-YI).",
    no_args_is_help=True,
    add_completion=False,
)
bench_app = typer.Typer(help="Benchmarks that print ratios measured in one run.", no_args_is_help=True)
ngsim_app = typer.Typer(help="NGSIM US-101: read trajectories, extract lane-change conflicts.", no_args_is_help=True)
intent_app = typer.Typer(help="Yielding-intention model: fit, query, evaluate, plot.", no_args_is_help=True)

app.add_typer(bench_app, name="bench")
app.add_typer(ngsim_app, name="ngsim")
app.add_typer(intent_app, name="intent")
