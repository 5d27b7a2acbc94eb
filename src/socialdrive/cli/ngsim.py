"""CLI commands of the ngsim group (thin: parse options, call socialdrive.ngsim).

Contract: ``socialdrive ngsim cases PATH --out cases.csv [--frames frames.csv]`` writes one
row per case (at least ``ego_id, conflict_id, lc_frame, start_frame, end_frame, label``)
and, with ``--frames``, one row per frame of every case (``case_id, frame, label, SVO, RA,
RV, RD``).  Bad input exits with code 2 and an ``error: <file>: line N: ...`` message.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from socialdrive.cli.apps import bench_app, ngsim_app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.features.evidence import feature_sets_help
from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE

#: the NGSIM file a calibration study reads
StudyPathArg = Annotated[Path, typer.Argument(
    help="NGSIM US-101 file (any layout ngsim cases reads)")]
ChunkOpt = Annotated[int, typer.Option("--chunksize", min=1000,
                                       help="rows per chunk while streaming the file")]
ProgressOpt = Annotated[bool | None, typer.Option("--progress/--no-progress",
                                                  help="progress bar (default: on a terminal)")]


@contextmanager
def echo_data_warnings() -> Iterator[None]:
    """Print the NGSIM data warnings (kept rows that look wrong) as `warning: ...` lines."""
    from socialdrive.ngsim.errors import NgsimDataWarning

    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NgsimDataWarning)
            yield
    finally:
        for w in caught:  # outside the block: other warnings go on as usual
            if issubclass(w.category, NgsimDataWarning):
                typer.echo(f"warning: {w.message}", err=True)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


@ngsim_app.command("cases")
@exits_2_on_bad_input
def cases_cmd(
    path: Annotated[Path, typer.Argument(help="NGSIM US-101 file: native .txt, CSV or the "
                                              "combined public CSV (plain or compressed)")],
    out: Annotated[Path, typer.Option("--out", help="cases CSV, one row per case")],
    frames: Annotated[Path | None, typer.Option(
        "--frames", help="frames CSV: case_id, frame, label, SVO, RA, RV, RD")] = None,
    rejected: Annotated[Path | None, typer.Option(
        "--rejected", help="CSV of the lane changes that are not cases, with the reason")
    ] = None,
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
    progress: ProgressOpt = None,
    features: Annotated[str, typer.Option(
        "--features", help=f"evidence set of --frames: {feature_sets_help()}")]
    = "paper",
) -> None:
    """Extract lane-change conflict cases (paper Section V) and label them."""
    from socialdrive.features.feature_sets import feature_names
    from socialdrive.ngsim.output import write_csv_atomic
    from socialdrive.ngsim.pipeline import run_pipeline
    from socialdrive.outputs import check_outputs

    feature_names(features)
    check_outputs({"--out": out, "--frames": frames, "--rejected": rejected}, {"PATH": path})
    with echo_data_warnings():
        result = run_pipeline(path, with_frames=frames is not None, chunksize=chunksize,
                              progress=progress, feature_set=features)
    typer.echo(result.summary())
    typer.echo(f"wrote {write_csv_atomic(result.cases, out)}")
    if frames is not None and result.frames is not None:
        typer.echo(f"wrote {write_csv_atomic(result.frames, frames)} "
                   f"({len(result.frames)} frames)")
    if rejected is not None:
        typer.echo(f"wrote {write_csv_atomic(result.rejected, rejected)}")


@ngsim_app.command("info")
@exits_2_on_bad_input
def info_cmd(
    path: Annotated[Path, typer.Argument(help="NGSIM file")],
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
    progress: ProgressOpt = None,
) -> None:
    """Check a file and print its layout, rows, vehicles, frames, lanes and repairs."""
    from socialdrive.ngsim.layouts import detect_layout
    from socialdrive.ngsim.store import build_store

    layout = detect_layout(path)
    with echo_data_warnings():
        store = build_store(path, chunksize=chunksize, progress=progress)
    typer.echo(store.stats.summary())
    typer.echo(f"layout={layout.name} compression={layout.compression}")
    if len(store):
        typer.echo(f"vehicles={len(store.vehicle_ids())} frames={int(store['frame'].min())}.."
                   f"{int(store['frame'].max())} lanes={sorted(set(store['lane'].tolist()))} "
                   f"classes={sorted(set(store['v_class'].tolist()))}")


@bench_app.command("ngsim")
@exits_2_on_bad_input
def bench_ngsim_cmd(
    rows: Annotated[int, typer.Option("--rows", min=1, help="rows of the generated file")
                    ] = 1_200_000,
    sample: Annotated[Path | None, typer.Option(
        "--sample", help="the NGSIM sample to replicate (default: $SOCIALDRIVE_NGSIM or "
                         "../shared/data/ngsim/)")] = None,
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
) -> None:
    """Replicate the sample to ~ROWS rows, run read + cases + frames; print rows/s, peak RSS."""
    from socialdrive.bench.ngsim import default_sample_path, run_bench

    report = run_bench(rows, sample or default_sample_path(), chunksize=chunksize)
    typer.echo(f"rows={report['rows']} file_mb={report['file_mb']:.1f} "
               f"chunksize={report['chunksize']} cases={report['cases']} "
               f"(yielding {report['yielding']}, passing {report['passing']}) "
               f"frames={report['frames']}")
    typer.echo(f"elapsed_s={report['elapsed_s']:.2f} (generating the file: "
               f"{report['generate_s']:.1f} s, not counted)")
    typer.echo(f"rows_per_s={report['rows_per_s']:.0f}")
    typer.echo(f"peak_rss_mb={report['peak_rss_mb']:.1f} (peak RSS, VmHWM, of a fresh "
               f"subprocess running only the pipeline; {report['baseline_rss_mb']:.1f} "
               f"after its imports)")
    typer.echo(f"traced_peak_mb={report['traced_peak_mb']:.1f} (tracemalloc peak of the "
               f"pipeline's own allocations, second subprocess)")


@ngsim_app.command("followers")
@exits_2_on_bad_input
def followers_cmd(
    path: StudyPathArg,
    out: Annotated[Path, typer.Option("--out", help="folder for followers.csv, followers.md, "
                                                    "followers.png")],
    sim_episodes: Annotated[int, typer.Option(
        "--sim-episodes", min=0, help="also measure this many highway-env episodes of the "
                                      "default config (0: NGSIM only)")] = 0,
    sim_policy: Annotated[str, typer.Option("--sim-policy", help="scripted AV policy")
                          ] = "merge",
    seed: Annotated[int, typer.Option("--seed", help="first episode seed")] = 0,
    sim_config: Annotated[list[str] | None, typer.Option(
        "--sim-config", help="JSON object of env config overrides for the simulated episodes "
                             "(repeatable: each config overlaid; default: the default config)")
    ] = None,
    sim_label: Annotated[list[str] | None, typer.Option(
        "--sim-label", help="legend name of each --sim-config, in order (default: sim, or "
                            "sim1, sim2, ... for several)")] = None,
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
    progress: ProgressOpt = None,
) -> None:
    """The new follower's response to every lane change into a main lane."""
    from socialdrive.atomic import atomic_write_text
    from socialdrive.ngsim.output import write_csv_atomic
    from socialdrive.ngsim.store import build_store
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import provenance_header
    from socialdrive.studies.calibration import followers as fl
    from socialdrive.studies.calibration.simulated import (
        check_policy,
        simulated_followers,
        simulated_table,
    )

    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    configs = sim_configs(sim_config or [], sim_label or [], sim_episodes)
    names = ["followers.csv", "followers.md", "followers.png"]
    if sim_episodes:
        names.append("followers_sim.csv")
    check_outputs({f"--out {n}": out / n for n in names}, {"PATH": path})
    if configs is None:  # neither option: the default config, one unlabelled output
        sim = simulated_followers(sim_episodes, sim_policy, seed) if sim_episodes else None
        others = None
    else:
        check_policy(sim_policy)
        others = [(label, simulated_followers(sim_episodes, sim_policy, seed, config),
                   f"config {json.dumps(config, sort_keys=True)}")
                  for label, config in configs]
        sim = simulated_table(others)
    with echo_data_warnings():
        store = build_store(path, chunksize=chunksize, progress=progress)
    tables = fl.measure_followers(store)
    background = fl.background_sample(store)
    md = fl.summary_markdown(tables, provenance_header(), fl.onset_sensitivity(store),
                             sim if others is None else None, background=background,
                             others=others)
    typer.echo(f"measured {len(tables.followers)} lane changes "
               f"({len(tables.rejected)} not measured)")
    typer.echo(f"wrote {write_csv_atomic(tables.followers.round(4), out / 'followers.csv')}")
    if sim is not None:
        of = (f"{sim_episodes} episodes" if others is None else
              f"{len(others)} x {sim_episodes} episodes; "
              + ", ".join(f"{n} {len(t)}" for n, t, _ in others))
        typer.echo(f"wrote {write_csv_atomic(sim.round(4), out / 'followers_sim.csv')} "
                   f"({len(sim)} of {of})")
    typer.echo(f"wrote {atomic_write_text(out / 'followers.md', md)}")
    overlay = None if others is None else [(n, t) for n, t, _ in others]
    typer.echo(f"wrote {fl.plot_followers(tables.followers, out / 'followers.png', other=sim if others is None else None, background=background, others=overlay)}")


def sim_configs(configs: list[str], labels: list[str], episodes: int
                ) -> list[tuple[str, dict]] | None:
    """(label, env config overrides) of each ``--sim-config``, validated before any work;
    None when neither ``--sim-config`` nor ``--sim-label`` is given (the default config, whose
    output is one unlabelled block).  One ``--sim-label`` without ``--sim-config`` names the default
    config.

    Raises:
        ValueError: a config is not a JSON object or has a bad key (named), the labels do not
            match the configs one to one, a label repeats, or no ``--sim-episodes``.
    """
    from socialdrive.cli.options import env_config_overrides

    if not configs and not labels:
        return None
    if episodes <= 0:
        raise ValueError("--sim-config/--sim-label need --sim-episodes N > 0")
    parsed = [env_config_overrides(None, c, option="--sim-config") for c in configs] or [{}]
    if not labels:
        labels = ["sim"] if len(parsed) == 1 else [f"sim{i + 1}" for i in range(len(parsed))]
    if len(labels) != len(parsed):
        raise ValueError(f"{len(labels)} --sim-label for {len(configs)} --sim-config: give one "
                         "label per config, in order (or none)")
    if len(set(labels)) != len(labels) or not all(label.strip() for label in labels):
        raise ValueError(f"--sim-label {labels}: labels must be non-empty and distinct")
    return list(zip(labels, parsed, strict=True))


@ngsim_app.command("headways")
@exits_2_on_bad_input
def headways_cmd(
    path: StudyPathArg,
    out: Annotated[Path, typer.Option("--out", help="folder for headways.csv, headways.md, "
                                                    "headways.png, headways_lc.csv")],
    lanes: Annotated[str, typer.Option("--lanes", help="lanes measured: 1..5 or 1,2,3")
                     ] = "1..5",
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
    progress: ProgressOpt = None,
) -> None:
    """Time headways (bumper gap / follower speed) in NGSIM's lanes, their lognormal fit, and
    the gaps lane changers accept."""
    from socialdrive.atomic import atomic_write_text
    from socialdrive.ngsim.output import write_csv_atomic
    from socialdrive.ngsim.store import build_store
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import provenance_header
    from socialdrive.studies.calibration import headways as hw

    rule = hw.HeadwayRule(lanes=hw.parse_lanes(lanes))
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    names = ["headways.csv", "headways_lc.csv", "headways.md", "headways.png"]
    check_outputs({f"--out {n}": out / n for n in names}, {"PATH": path})
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    with echo_data_warnings():
        store = build_store(path, chunksize=chunksize, progress=progress)
    tables = hw.measure_headways(store, rule)
    fits = hw.fit_groups(tables, rule.lanes)
    all_fit = fits[0][1]
    typer.echo(f"headways={len(tables.headways)} vehicles={all_fit.groups} "
               f"median_s={all_fit.median:.3f} {list(map(lambda x: round(x, 3), all_fit.median_ci))} "
               f"sigma={all_fit.sigma:.3f} {list(map(lambda x: round(x, 3), all_fit.sigma_ci))} "
               f"p2_s={all_fit.quantiles[0.02]:.3f}")
    out.mkdir(parents=True, exist_ok=True)
    typer.echo(f"wrote {write_csv_atomic(tables.headways.round(4), out / 'headways.csv')}")
    typer.echo(f"wrote {write_csv_atomic(tables.lane_changes.round(4), out / 'headways_lc.csv')}")
    md = hw.summary_markdown(tables, fits, provenance_header(), rule)
    typer.echo(f"wrote {atomic_write_text(out / 'headways.md', md)}")
    typer.echo(f"wrote {hw.plot_headways(tables, fits, out / 'headways.png')}")


@ngsim_app.command("us101")
@exits_2_on_bad_input
def us101_cmd(
    path: StudyPathArg,
    out: Annotated[Path, typer.Option("--out", help="folder for us101_parameters.csv and "
                                                    "us101_parameters.md")],
    preset: Annotated[str, typer.Option("--preset", help="the scenario preset whose values "
                                                         "stand beside the quantiles")] = "us101",
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
    progress: ProgressOpt = None,
) -> None:
    """US-101's merge in NGSIM: target-lane speeds and headways, the auxiliary lane, accepted
    gaps, the new followers' braking (from the speed derivative) and onset delays, p10/p50/p90,
    beside the preset's values."""
    from socialdrive.atomic import atomic_write_text
    from socialdrive.ngsim.output import write_csv_atomic
    from socialdrive.ngsim.store import build_store
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import provenance_header
    from socialdrive.sim.config import make_config
    from socialdrive.studies.calibration import us101

    config = make_config({"preset": preset})  # ValueError naming a bad preset, before any work
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    names = ["us101_parameters.csv", "us101_parameters.md"]
    check_outputs({f"--out {n}": out / n for n in names}, {"PATH": path})
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    with echo_data_warnings():
        store = build_store(path, chunksize=chunksize, progress=progress)
    table, notes = us101.parameter_table(store)
    out.mkdir(parents=True, exist_ok=True)
    csv = table.assign(preset=us101.preset_values(table, config))
    typer.echo(f"wrote {write_csv_atomic(csv.round(4), out / 'us101_parameters.csv')}")
    md = us101.table_markdown(table, notes, provenance_header(), config, preset)
    typer.echo(f"wrote {atomic_write_text(out / 'us101_parameters.md', md)}")
