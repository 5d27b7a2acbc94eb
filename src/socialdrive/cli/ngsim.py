"""CLI commands of the ngsim group (thin: parse options, call socialdrive.ngsim).

Contract: ``socialdrive ngsim cases PATH --out cases.csv [--frames frames.csv]`` writes one
row per case (at least ``ego_id, conflict_id, lc_frame, start_frame, end_frame, label``)
and, with ``--frames``, one row per frame of every case (``case_id, frame, label, SVO, RA,
RV, RD``).  Bad input exits with code 2 and an ``error: <file>: line N: ...`` message.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from socialdrive.cli.apps import bench_app, ngsim_app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE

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
        "--features", help="evidence set of --frames: paper (SVO, RA, RV, RD) or paper+res "
                           "(plus RES, the TV's deceleration beyond its own car-following)")]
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
    from socialdrive.ngsim.bench import default_sample_path, run_bench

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
    path: Annotated[Path, typer.Argument(help="NGSIM US-101 file (any layout ngsim cases reads)")],
    out: Annotated[Path, typer.Option("--out", help="folder for followers.csv, followers.md, "
                                                    "followers.png")],
    sim_episodes: Annotated[int, typer.Option(
        "--sim-episodes", min=0, help="also measure this many highway-env episodes of the "
                                      "default config (0: NGSIM only)")] = 0,
    sim_policy: Annotated[str, typer.Option("--sim-policy", help="scripted AV policy")
                          ] = "merge",
    seed: Annotated[int, typer.Option("--seed", help="first episode seed")] = 0,
    chunksize: ChunkOpt = DEFAULT_CHUNKSIZE,
    progress: ProgressOpt = None,
) -> None:
    """The new follower's response to every lane change into a main lane (issue 11)."""
    from socialdrive.atomic import atomic_write_text
    from socialdrive.ngsim import followers as fl
    from socialdrive.ngsim.output import write_csv_atomic
    from socialdrive.ngsim.store import build_store
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import provenance_header

    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    names = ["followers.csv", "followers.md", "followers.png"]
    if sim_episodes:
        names.append("followers_sim.csv")
    check_outputs({f"--out {n}": out / n for n in names}, {"PATH": path})
    sim = _sim_followers(sim_episodes, sim_policy, seed) if sim_episodes else None
    with echo_data_warnings():
        store = build_store(path, chunksize=chunksize, progress=progress)
    tables = fl.measure_followers(store)
    background = fl.background_sample(store)
    md = fl.summary_markdown(tables, provenance_header(), fl.onset_sensitivity(store), sim,
                             background=background)
    typer.echo(f"measured {len(tables.followers)} lane changes "
               f"({len(tables.rejected)} not measured)")
    typer.echo(f"wrote {write_csv_atomic(tables.followers.round(4), out / 'followers.csv')}")
    if sim is not None:
        typer.echo(f"wrote {write_csv_atomic(sim.round(4), out / 'followers_sim.csv')} "
                   f"({len(sim)} of {sim_episodes} episodes)")
    typer.echo(f"wrote {atomic_write_text(out / 'followers.md', md)}")
    typer.echo(f"wrote {fl.plot_followers(tables.followers, out / 'followers.png', other=sim, background=background)}")


def _sim_followers(episodes: int, policy: str, seed: int):
    """The follower measurement on highway-env episodes of the default config."""
    import pandas as pd

    from socialdrive.ngsim.followers import measure_log
    from socialdrive.sim.constants import VEHICLE_LENGTH
    from socialdrive.sim.episodes import run_episode
    from socialdrive.sim.highway.interactions import highway_env_factory
    from socialdrive.sim.highway.policies import make_policy
    from socialdrive.sim.interactions import lane_change_frame

    make_policy(policy)  # validates the name first
    env = highway_env_factory({})
    rows = []
    for s in range(seed, seed + episodes):
        outcome = run_episode(env, make_policy(policy, seed=s), seed=s)
        log = pd.DataFrame(env.unwrapped.frame_log())
        lc = lane_change_frame(log["av_lane"].to_numpy())
        m = None if lc is None else measure_log(log, lc, VEHICLE_LENGTH)
        if m is not None:
            rows.append({"seed": s, "label": outcome.tv_intention, "lc_frame": lc, **m})
    return pd.DataFrame(rows)
