"""`socialdrive voi`: the reference policies on the same episodes and the value of information
(thin: `socialdrive.experiments.voi` does the work)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from socialdrive.cli.apps import app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.cli.options import env_config_overrides


@app.command("voi")
@exits_2_on_bad_input
def voi_cmd(
    episodes: Annotated[int, typer.Option(help="episodes, the same ones for every policy")] = 1000,
    preset: Annotated[str | None, typer.Option(help="scenario preset (default: the paper world)")] = None,
    config: Annotated[str | None, typer.Option(help="JSON object of env config overrides")] = None,
    backend: Annotated[str, typer.Option(help="batch (numpy, fast) or highway (highway-env, slow)")] = "batch",
    seed: Annotated[int, typer.Option(help="scenario seed (highway: the first episode's seed)")] = 0,
    threshold: Annotated[float, typer.Option(help="estimate: trust the TV when P(yield) >= this")] = 0.5,
    model: Annotated[Path | None, typer.Option(help="intention model JSON for estimate "
                                                    "(default: the packaged sim model)")] = None,
) -> None:
    """Collision, success and neither rates of cautious, trusting, oracle and estimate on the
    same episodes, then voi_success (oracle - best blind) and recovered (estimate's share)."""
    from socialdrive.experiments.voi import VoiSettings, format_voi, run_voi
    from socialdrive.provenance import provenance_header

    loaded = None
    if model is not None:
        from socialdrive.intent.model_io import load_model

        loaded = load_model(model)
    settings = VoiSettings(episodes=episodes, backend=backend,
                           config=env_config_overrides(preset, config), seed=seed,
                           threshold=threshold, model=loaded)
    results = run_voi(settings)
    typer.echo(provenance_header() + format_voi(settings, results))
