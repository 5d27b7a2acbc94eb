"""`socialdrive voi`: the reference policies on the same episodes and the value of information
(thin: `socialdrive.studies.voi.value` does the work)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from socialdrive.cli.apps import app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.cli.options import (
    ESTIMATOR_HELP,
    MODEL_HELP,
    env_config_overrides,
    packaged_or_path,
)
from socialdrive.studies.voi.names import BLIND, ESTIMATES, PLANNERS, REFERENCES

#: `socialdrive.studies.voi.value.MAX_EPISODES` (not imported here: the CLI imports the
#: experiments when a command runs)
MAX_EPISODES = 10_000_000
EPISODES_HELP = (f"(1 to {MAX_EPISODES:,}; batch: about 550 a second with --no-planners, 20-30 "
                 "with the planners; 90 bytes each)")


def _check_episodes(command: str, episodes: int) -> None:
    """--episodes within `voi.EPISODES`, named as the option (before any work)."""
    from socialdrive.bounds import check_bounds
    from socialdrive.studies.voi.value import EPISODES

    check_bounds({"--episodes": episodes}, {"--episodes": EPISODES}, what=command)


#: `socialdrive voi`'s help, from the policy tuples of `socialdrive.studies.voi.names`
VOI_HELP = (f"Collision, success and neither rates of {', '.join(REFERENCES + ESTIMATES)} and the "
            f"look-ahead planners ({', '.join(PLANNERS)}) on the same episodes, then voi_success "
            f"(oracle - best blind, the blind ones: {', '.join(BLIND)}), recovered (estimate's "
            "share: the intention model's network), recovered_belief (estimate-belief's share: "
            "the belief filter), and the time-to-merge and courtesy differences.")
THRESHOLD_HELP = f"{' and '.join(ESTIMATES)}: trust a TV when its P(yield) >= this"


@app.command("voi", help=VOI_HELP)
@exits_2_on_bad_input
def voi_cmd(
    episodes: Annotated[int, typer.Option(help="episodes, the same ones for every policy "
                                                + EPISODES_HELP)] = 1000,
    preset: Annotated[str | None, typer.Option(help="scenario preset (default: the paper world)")] = None,
    config: Annotated[str | None, typer.Option(help="JSON object of env config overrides")] = None,
    backend: Annotated[str, typer.Option(help="batch (numpy, fast) or highway (highway-env, slow)")] = "batch",
    seed: Annotated[int, typer.Option(help="scenario seed (highway: the first episode's seed)")] = 0,
    threshold: Annotated[float, typer.Option(help=THRESHOLD_HELP)] = 0.5,
    model: Annotated[Path | None, typer.Option(callback=packaged_or_path,
                                               help=f"intention model for estimate: {MODEL_HELP} "
                                                    "(default: sim)")] = None,
    csv: Annotated[Path | None, typer.Option(
        "--csv", help="also write the numbers as a one-row CSV (the VOI map's columns, plus "
                      "preset, command and revision)")] = None,
    planners: Annotated[bool, typer.Option(
        "--planners/--no-planners", help="also the look-ahead planners planner-blind, "
                                         "planner-informed, planner-exact (batch only)")] = True,
    planner_copies: Annotated[int, typer.Option(
        help="planners: scenario copies per env and decision (2 to 1024)")] = 16,
    planner_horizon: Annotated[float, typer.Option(
        help="planners: look-ahead in seconds (0.5 to 60)")] = 6.0,
    policy: Annotated[list[str] | None, typer.Option(
        "--policy", help="a policy of your own played beside the references on the same "
                         "episodes (repeatable; batch): module:attribute (a callable obs -> "
                         "actions, an SB3 model or an agent) or an SB3 model's .zip, seeing the "
                         "Kinematics observation")] = None,
    estimator: Annotated[list[str] | None, typer.Option(
        "--estimator", help=f"an intention estimator played as estimate's gap rule on its "
                            f"P(yield), a row estimate[SPEC] beside the references (repeatable; "
                            f"batch): {ESTIMATOR_HELP}")] = None,
) -> None:
    # the help: VOI_HELP
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import command_line, git_revision, provenance_header
    from socialdrive.studies.voi.value import (
        VoiSettings,
        format_voi,
        run_voi,
        summarise_voi,
        write_voi_csv,
    )

    _check_episodes("voi", episodes)
    if csv is not None:
        if csv.suffix.lower() != ".csv":
            raise ValueError(f"--csv {csv}: give a .csv file name")
        check_outputs({"--csv": csv}, {"--model": model} if model is not None else {})
    loaded = None
    if model is not None:
        from socialdrive.intent.model_io import load_model

        loaded = load_model(model)
    extra = ()
    if policy:
        from socialdrive.runs.external import load_policy_spec

        extra = tuple((spec, load_policy_spec(spec)) for spec in policy)
    estimators = ()
    if estimator:
        from socialdrive.agents.estimators import load_estimator

        estimators = tuple((spec, load_estimator(spec)) for spec in estimator)
    settings = VoiSettings(episodes=episodes, backend=backend,
                           config=env_config_overrides(preset, config), seed=seed,
                           threshold=threshold, model=loaded, planners=planners,
                           planner_copies=planner_copies, planner_horizon=planner_horizon,
                           extra=extra, estimators=estimators)
    header = provenance_header()  # the revision that runs, not the one there when it ends
    summary = summarise_voi(settings, run_voi(settings))
    typer.echo(header + format_voi(settings, summary))
    if csv is not None:
        write_voi_csv(csv, settings, summary, command=command_line(), revision=git_revision())
        typer.echo(f"wrote {csv}")


@app.command("voi-map")
@exits_2_on_bad_input
def voi_map_cmd(
    axis: Annotated[list[str], typer.Option(
        "--axis", help="KEY=V1,V2,... a config knob and its values (JSON; none for None); "
                       "1 to 4 of them: rows, columns, panels across, panels down of the "
                       "heat map")],
    out: Annotated[Path, typer.Option("--out", help="the map's CSV; beside it <stem>.png (heat "
                                                    "map of voi_success), <stem>_planner.png "
                                                    "(of voi_planner, with the planners) and "
                                                    "<stem>.md (table, provenance)")],
    episodes: Annotated[int, typer.Option(help="episodes per cell, the same for every policy "
                                                + EPISODES_HELP)] = 4000,
    preset: Annotated[str | None, typer.Option(help="base scenario preset")] = None,
    config: Annotated[str | None, typer.Option(help="JSON object of base env config overrides")] = None,
    backend: Annotated[str, typer.Option(help="batch (numpy, fast) or highway (slow)")] = "batch",
    seed: Annotated[int, typer.Option(help="scenario seed of every cell")] = 0,
    threshold: Annotated[float, typer.Option(help=THRESHOLD_HELP)] = 0.5,
    model: Annotated[Path | None, typer.Option(callback=packaged_or_path,
                                               help=f"intention model for estimate: {MODEL_HELP} "
                                                    "(default: sim)")] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="replace the rows of the map at --out that this map would drop (other "
                        "axes or values, other settings)")] = False,
    planners: Annotated[bool, typer.Option(
        "--planners/--no-planners", help="also the look-ahead planners (batch only; slower)")] = True,
) -> None:
    """`socialdrive voi` on every cell of a grid of config knobs: a CSV, a heat map and a table.

    Cells are written as they finish; a rerun with the same settings and --out reuses them. A
    rerun that would drop rows of the map at --out is refused unless --force; one process at a
    time writes a map."""
    from socialdrive.atomic import atomic_write_files
    from socialdrive.outputs import check_outputs
    from socialdrive.progress import Progress
    from socialdrive.provenance import provenance_header
    from socialdrive.studies.voi import value_map as vm
    from socialdrive.studies.voi.value import VoiSettings

    _check_episodes("voi-map", episodes)
    if out.suffix.lower() != ".csv":
        raise ValueError(f"--out {out}: give a .csv file name")
    png, md = out.with_suffix(".png"), out.with_suffix(".md")
    planner_png = out.with_name(f"{out.stem}_planner.png")  # with the planners: voi_planner's map
    inputs = {"--model": model} if model is not None else {}
    check_outputs({"--out": out, "--out (png)": png, "--out (md)": md,
                   **({"--out (planner png)": planner_png} if planners else {})}, inputs)
    loaded = None
    if model is not None:
        from socialdrive.intent.model_io import load_model

        loaded = load_model(model)
    base = VoiSettings(episodes=episodes, backend=backend,
                       config=env_config_overrides(preset, config), seed=seed,
                       threshold=threshold, model=loaded, planners=planners)
    settings = vm.MapSettings(base, tuple(vm.parse_axis(a) for a in axis))
    header = provenance_header()  # the revision that runs, not the one there when it ends

    def on_cell(description: str, row: dict, reused: bool) -> None:
        bar.update(1, cell=description)
        typer.echo(f"{description}: voi_success={row['voi_success']:+.2f} "
                   f"[{row['voi_lo']:+.2f}, {row['voi_hi']:+.2f}]{' (reused)' if reused else ''}")

    with vm.map_lock(out):  # one writer of the map, from its first read to its last write
        bar = Progress(len(settings.cells()), "voi map", unit="cell")
        try:
            table = vm.run_map(settings, out, on_cell, force=force)
        finally:
            bar.close()
        files = {png: vm.map_png(table, settings.axes),
                 md: vm.map_markdown(table, settings, header)}
        if planners:
            files[planner_png] = vm.map_png(table, settings.axes, metric="voi_planner")
        atomic_write_files(files)
    for path in (out, *files):
        typer.echo(f"wrote {path}")
