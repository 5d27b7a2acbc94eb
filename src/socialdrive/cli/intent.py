"""CLI commands of the intent group (thin: parse options, call socialdrive.intent)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from socialdrive.atomic import atomic_write_text
from socialdrive.cli.apps import bench_app, intent_app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.cli.options import (
    ESTIMATOR_HELP,
    MODEL_HELP,
    POLICIES_LISTED,
    PRESETS_LISTED,
    packaged_or_path,
)
from socialdrive.features.evidence import extra_features, feature_sets_help, get_feature
from socialdrive.features.interaction import FEATURES
from socialdrive.intent.discretise import check_k
from socialdrive.intent.model import DEFAULT_K, DEFAULT_P1, DEFAULT_P2
from socialdrive.intent.temporal import DEFAULT_EPS, DEFAULT_FORGET, DEFAULT_TEMPER
from socialdrive.outputs import check_outputs
from socialdrive.studies.intention.belief import DEFAULT_PRESETS, OFFSETS

FramesOpt = Annotated[Path, typer.Option("--frames", help="frames CSV: case_id, frame, label, "
                                                           f"{', '.join(FEATURES)}")]
FeaturesOpt = Annotated[str, typer.Option(
    "--features", help=f"evidence set: {feature_sets_help()}")]
KOpt = Annotated[int, typer.Option("--k", help="bins per evidence variable (1..1000)")]
P1Opt = Annotated[float, typer.Option("--p1", help="lower support percentile (eq. 7)")]
P2Opt = Annotated[float, typer.Option("--p2", help="upper support percentile (eq. 7)")]


#: fewer cases of a class than this, and its Gaussians rest on too little to trust its posteriors
MIN_CLASS_CASES = 10


def few_cases_warnings(df, where: str) -> list[str]:
    """One line per class (yielding, passing) with fewer than `MIN_CLASS_CASES` cases in the
    frames table `df` (cases by `case_id`)."""
    import pandas as pd

    from socialdrive.intent.labels import parse_labels

    per_case = pd.Series(parse_labels(df["label"], where), index=df["case_id"]).groupby(
        level=0).first()
    counts = {"yielding": int((per_case == 1).sum()), "passing": int((per_case == 0).sum())}
    return [f"{where}: only {n} {c} case{'s' * (n != 1)} (of {len(per_case)}): its class's "
            f"Gaussians rest on too few cases, and the posteriors of this model lean on them "
            f"(at least {MIN_CLASS_CASES} of each class are advised)"
            for c, n in counts.items() if n < MIN_CLASS_CASES]


@intent_app.command("fit")
@exits_2_on_bad_input
def fit_cmd(frames: FramesOpt, out: Annotated[Path, typer.Option("--out")] = Path("model.json"),
            k: KOpt = DEFAULT_K, p1: P1Opt = DEFAULT_P1, p2: P2Opt = DEFAULT_P2,
            features: FeaturesOpt = "paper") -> None:
    """Fit the Bayesian network on a frames table; write model.json and model.bifxml."""
    from socialdrive.features.feature_sets import feature_names
    from socialdrive.intent.frames_table import read_frames, require_features
    from socialdrive.intent.model import fit_model
    from socialdrive.intent.model_io import bifxml_path, save_model

    check_k(k, "--k")
    feature_names(features)
    check_outputs({"--out": out, "--out (its .bifxml)": bifxml_path(out)}, {"--frames": frames})
    df = read_frames(frames)
    require_features(df, features, str(frames))
    model = fit_model(df, df["label"], k=k, p1=p1, p2=p2, feature_set=features)
    json_path, bif = save_model(model, out)
    typer.echo(f"prior P(yielding)={model.prior[1]:.4f} from {len(df)} frames")
    for warning in few_cases_warnings(df, str(frames)):
        typer.echo(f"warning: {warning}", err=True)
    typer.echo(f"wrote {json_path}")
    typer.echo(f"wrote {bif}")


@intent_app.command("record")
@exits_2_on_bad_input
def record_cmd(
    out: Annotated[Path, typer.Option("--out", help="frames CSV (the `ngsim cases --frames` "
                                                     "columns plus lc_frame)")],
    episodes: Annotated[int, typer.Option("--episodes", help="episodes; episode i uses seed "
                                                             "SEED + i")] = 400,
    policy: Annotated[str, typer.Option("--policy", help=f"scripted AV policy: "
                                                         f"{POLICIES_LISTED}")] = "merge",
    seed: Annotated[int, typer.Option("--seed", help="seed of the first episode")] = 0,
    cases: Annotated[Path | None, typer.Option(
        "--cases", help="cases CSV: one row per case with seed, window and outcome")] = None,
    series: Annotated[Path | None, typer.Option(
        "--series", help="per-vehicle series CSV for `intent plot --series`: per case and frame "
                         "of --out, the AV (ego_*) and the case's TV (tv_*): x, v, a, y "
                         "(m, m/s, m/s^2)")] = None,
    preset: Annotated[str | None, typer.Option(
        "--preset", help=f"scenario preset ({PRESETS_LISTED}), applied as "
                         "make_config({'preset': P, **config})")] = None,
    config: Annotated[str | None, typer.Option("--config", help="JSON object of config "
                                                                "overrides")] = None,
    progress: Annotated[bool, typer.Option(
        "--progress/--no-progress", help="progress on stderr: a bar on a terminal, a line every "
                                         "5 % otherwise")] = True,
    backend: Annotated[str, typer.Option("--backend", help="highway (highway-env, episode i "
                                                           "seeded SEED + i) or batch (numpy, "
                                                           "episode i from stream SEED + i)")]
    = "highway",
    features: FeaturesOpt = "paper",
) -> None:
    """Record labelled simulator interactions (label = the TV's hidden intention)."""
    from socialdrive.cli.options import env_config_overrides
    from socialdrive.features.feature_sets import feature_names
    from socialdrive.sim.highway.interactions import record_interactions
    from socialdrive.sim.interactions import check_writable, write_table

    overrides = env_config_overrides(preset, config)  # an unknown preset: exit 2 naming them
    feature_names(features)
    for name, path in (("--out", out), ("--cases", cases), ("--series", series)):
        if path is not None:
            try:
                check_writable(path)  # first: its "is a folder" / unwritable-folder messages
            except ValueError as exc:
                raise ValueError(f"{name}: {exc}") from exc
    check_outputs({"--out": out, "--cases": cases, "--series": series})
    if backend == "batch":
        from socialdrive.sim.batch.interactions import record_batch_interactions

        result = record_batch_interactions(episodes, policy, seed, overrides,
                                           feature_set=features)
    elif backend == "highway":
        result = record_interactions(episodes, policy, seed, overrides, progress=progress,
                                     feature_set=features)
    else:
        raise ValueError(f"--backend {backend!r}; allowed: highway, batch")
    typer.echo(result.summary())
    if len(result.frames) == 0:
        raise ValueError("no episode had a lane change: nothing to write")
    typer.echo(f"wrote {write_table(result.frames, out)} ({len(result.frames)} frames)")
    if cases is not None:
        typer.echo(f"wrote {write_table(result.cases, cases)} ({len(result.cases)} cases)")
    if series is not None:
        typer.echo(f"wrote {write_table(result.series, series)} ({len(result.series)} rows)")


@intent_app.command("posterior")
@exits_2_on_bad_input
def posterior_cmd(
    model: Annotated[Path, typer.Option("--model", callback=packaged_or_path,
                                        help=f"{MODEL_HELP} (`intent fit` writes one)")],
    svo: Annotated[float, typer.Option("--svo", help="SVO angle (deg)")],
    ra: Annotated[float, typer.Option("--ra", help="relative acceleration AV-TV (m/s^2)")],
    rv: Annotated[float, typer.Option("--rv", help="relative speed AV-TV (m/s)")],
    rd: Annotated[float, typer.Option("--rd", help="relative distance AV-TV (m)")],
    res: Annotated[float | None, typer.Option(
        "--res", help="RES, the TV's acceleration beyond its IDM car-following (m/s^2); only "
                      "for a paper+res model, where leaving it out means not observed")] = None,
    evidence: Annotated[list[str] | None, typer.Option(
        "--evidence", help="NAME=VALUE of a feature beyond the paper's (registered: "
                           f"{', '.join(extra_features())}), repeatable; only for a model with "
                           "that node, where leaving it out means not observed")] = None,
) -> None:
    """P(yielding | SVO, RA, RV, RD [, the model's further features]), printed as the last line."""
    from socialdrive.intent.model_io import load_model
    from socialdrive.intent.posterior import bin_indices, check_evidence_value, posterior_yield

    given = {"SVO": (svo, "--svo"), "RA": (ra, "--ra"), "RV": (rv, "--rv"), "RD": (rd, "--rd")}
    if res is not None:
        given["RES"] = (res, "--res")
    for item in evidence or []:
        name, sep, value = item.partition("=")
        get_feature(name.strip())  # an unknown name: refused, listing the registered ones
        if not sep or name.strip() in given:
            raise ValueError(f"--evidence {item!r}: NAME=VALUE of a feature not given otherwise")
        try:
            given[name.strip()] = (float(value), f"--evidence {name.strip()}")
        except ValueError:
            raise ValueError(f"--evidence {item!r}: {value!r} is not a number") from None
    for name, (value, option) in given.items():
        check_evidence_value(name, value, option)
    m = load_model(model)
    unused = [option for name, (_, option) in given.items() if name not in m.features]
    if unused:
        raise ValueError(f"{', '.join(unused)}: the model {model} has the feature set "
                         f"{m.feature_set!r}, without "
                         f"{', '.join(n for n in given if n not in m.features)}")
    ev = {name: [given[name][0] if name in given else float("nan")] for name in m.features}
    bins = bin_indices(m, ev)[0]
    typer.echo("bins " + " ".join(f"{n}={int(b)}" for n, b in zip(ev, bins, strict=True)))
    typer.echo(f"{float(posterior_yield(m, ev)[0]):.6f}")


@intent_app.command("evaluate")
@exits_2_on_bad_input
def evaluate_cmd(
    frames: FramesOpt,
    test_frames: Annotated[Path | None, typer.Option(
        "--test-frames", help="cross-domain: fit on --frames, test on this table")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="write the markdown here")] = None,
    k: KOpt = DEFAULT_K, p1: P1Opt = DEFAULT_P1, p2: P2Opt = DEFAULT_P2,
    temper: Annotated[float, typer.Option(help="filter likelihood exponent")] = DEFAULT_TEMPER,
    forget: Annotated[float, typer.Option(help="filter forgetting factor")] = DEFAULT_FORGET,
    eps: Annotated[float, typer.Option(help="filter posterior clip")] = DEFAULT_EPS,
    before_lc: Annotated[bool, typer.Option(
        "--before-lc", help="fit and score only frames up to each lane-change point")] = False,
    groups: Annotated[Path | None, typer.Option(
        "--groups", help="per-case CSV (case_id + --group-by column) of the test cases: "
                         "also score per group")] = None,
    group_by: Annotated[str | None, typer.Option(
        "--group-by", help="column of --groups to split the test cases by")] = None,
    splits: Annotated[bool, typer.Option(
        "--splits", help="also score per --group-by group and per time bin before the lane "
                         "change, with 95 % intervals (markdown tables)")] = False,
    split_csv: Annotated[Path | None, typer.Option(
        "--split-csv", help="write the split scores here (implies --splits)")] = None,
    split_png: Annotated[Path | None, typer.Option(
        "--split-png", help="accuracy vs time before the lane change, one line per group "
                            "(implies --splits)")] = None,
    features: FeaturesOpt = "paper",
) -> None:
    """Leave-one-case-out (or cross-domain) evaluation against the baselines."""
    from socialdrive.features.feature_sets import feature_names
    from socialdrive.intent.frames_table import read_frames, require_features
    from socialdrive.studies.intention.crossval import EvalSettings, evaluate_frames
    from socialdrive.studies.intention.group_scores import read_case_groups
    from socialdrive.studies.intention.report import evaluation_report

    if (groups is None) != (group_by is None):
        raise ValueError("--groups and --group-by go together")
    check_k(k, "--k")
    feature_names(features)
    check_outputs({"--out": out, "--split-csv": split_csv, "--split-png": split_png},
                  {"--frames": frames, "--test-frames": test_frames, "--groups": groups})
    case_groups = read_case_groups(groups, group_by) if groups and group_by else None
    train = read_frames(frames)
    test = read_frames(test_frames) if test_frames is not None else None
    require_features(train, features, str(frames))
    if test is not None:
        require_features(test, features, str(test_frames))
    settings = EvalSettings(k=k, p1=p1, p2=p2, temper=temper, forget=forget, eps=eps,
                            before_lc=before_lc, features=features)
    result = evaluate_frames(train, test, settings)
    report = evaluation_report(result, test if test is not None else train, case_groups,
                               group_by, groups.name if groups else "",
                               splits or split_csv is not None or split_png is not None)
    text, split_table = report.text, report.split_table
    typer.echo(text)
    if out is not None:
        atomic_write_text(out, text)
        typer.echo(f"wrote {out}")
    if split_table is not None and split_csv is not None:
        from socialdrive.atomic import atomic_write

        atomic_write(split_csv, lambda tmp: split_table.to_csv(tmp, index=False))
        typer.echo(f"wrote {split_csv}")
    if split_table is not None and split_png is not None:
        from socialdrive.provenance import git_revision
        from socialdrive.studies.intention.splits import plot_split_accuracy

        plot_split_accuracy(split_table, split_png, group_by or "group",
                            title=f"{frames.name}: {result.mode}, features {features} "
                                  f"(revision {git_revision()})")
        typer.echo(f"wrote {split_png}")


@intent_app.command("plot")
@exits_2_on_bad_input
def plot_cmd(
    frames: FramesOpt,
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("results/intent"),
    series: Annotated[Path | None, typer.Option(
        "--series", help="per-vehicle series CSV: case_id, frame, ego_x, ego_v, ego_a, tv_x, "
                         "tv_v, tv_a [, ego_y, tv_y]")] = None,
    ngsim: Annotated[Path | None, typer.Option(
        "--ngsim", help="NGSIM file the cases came from (with --cases; instead of --series)")
    ] = None,
    cases: Annotated[Path | None, typer.Option(
        "--cases", help="cases CSV of `socialdrive ngsim cases` (with --ngsim)")] = None,
    model: Annotated[Path | None, typer.Option("--model", callback=packaged_or_path,
                                               help=f"{MODEL_HELP} (else fit)")] = None,
    yield_case: Annotated[str | None, typer.Option(help="yielding case to draw")] = None,
    pass_case: Annotated[str | None, typer.Option(help="passing case to draw")] = None,
) -> None:
    """SVO density per class (Fig. 11); per case posterior, time series, space-time."""
    from socialdrive.intent.frames_table import read_frames
    from socialdrive.intent.model_io import load_model
    from socialdrive.studies.intention.plot_cases import PLOT_FILES, plot_all, read_series

    if (ngsim is None) != (cases is None):
        raise ValueError("--ngsim and --cases go together")
    if series is not None and ngsim is not None:
        raise ValueError("give either --series or --ngsim/--cases, not both")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder (the plots are written "
                         f"into it)")
    check_outputs({f"--out ({name})": out / name for name in PLOT_FILES},
                  {"--frames": frames, "--series": series, "--ngsim": ngsim,
                   "--cases": cases, "--model": model})
    df = read_frames(frames)
    s = read_series(series) if series is not None else None
    if ngsim is not None and cases is not None:
        from socialdrive.cli.ngsim import echo_data_warnings
        from socialdrive.studies.intention.ngsim_series import read_case_series

        with echo_data_warnings():
            s = read_case_series(ngsim, cases)
    m = load_model(model) if model is not None else None
    for p in plot_all(df, out, s, m, yield_case, pass_case):
        typer.echo(f"wrote {p}")


@intent_app.command("belief")
@exits_2_on_bad_input
def belief_cmd(
    out: Annotated[Path, typer.Option("--out", help="the AUC table (.md); beside it <stem>.png, "
                                                     "the AUC against the time from the commit")],
    preset: Annotated[list[str] | None, typer.Option(
        "--preset", help=f"scenario preset ({PRESETS_LISTED}), repeatable: one table and panel "
                         f"each (default: {', '.join(DEFAULT_PRESETS)})")] = None,
    episodes: Annotated[int, typer.Option("--episodes", help="batch episodes per preset (env "
                                                             "i from stream SEED + i)")] = 400,
    policy: Annotated[str, typer.Option("--policy", help=f"scripted AV policy: "
                                                         f"{POLICIES_LISTED}")] = "merge",
    seed: Annotated[int, typer.Option("--seed", help="scenario seed")] = 0,
    config: Annotated[str | None, typer.Option("--config", help="JSON object of config "
                                                                "overrides, on every preset")] = None,
    model: Annotated[Path | None, typer.Option(
        "--model", callback=packaged_or_path,
        help=f"the network's intention model: {MODEL_HELP} (default: sim)")] = None,
    estimator: Annotated[list[str] | None, typer.Option(
        "--estimator", help=f"an intention estimator of your own, a column and a curve beside "
                            f"the two (repeatable): {ESTIMATOR_HELP}")] = None,
) -> None:
    """The belief filter against the paper's network (and estimators of your own): AUC of
    P(yield) of the TV the AV merges in front of, against its true intention, by time from the
    lane-change decision."""
    from socialdrive.atomic import atomic_write_files
    from socialdrive.cli.options import env_config_overrides
    from socialdrive.provenance import provenance_header
    from socialdrive.studies.intention import belief as study

    if out.suffix.lower() != ".md":
        raise ValueError(f"--out {out}: give a .md file name")
    png = out.with_suffix(".png")
    check_outputs({"--out": out, "--out (png)": png}, {"--model": model})
    presets = list(preset or DEFAULT_PRESETS)
    overrides = [env_config_overrides(p, config) for p in presets]  # all checked before any work
    loaded = None
    if model is not None:
        from socialdrive.intent.model_io import load_model

        loaded = load_model(model)
    header = provenance_header()
    results = []
    from socialdrive.agents.estimators import load_estimator

    for spec in estimator or []:
        load_estimator(spec)  # each checked before any work
    for p, cfg in zip(presets, overrides, strict=True):
        own = {spec: load_estimator(spec) for spec in estimator or []}  # fresh for each preset
        traces = study.compare_beliefs(episodes, cfg, policy=policy, seed=seed, model=loaded,
                                       estimators=own)
        rows = study.auc_by_offset(traces, OFFSETS, seed=seed)
        results.append((traces, rows))
        typer.echo(f"{p}: {len(traces.commit)} episodes with a lane change")
    text = study.auc_markdown(results, header)
    atomic_write_files({out: text, png: study.auc_png(results, header)})
    typer.echo(text)
    for path in (out, png):
        typer.echo(f"wrote {path}")


@bench_app.command("intent")
@exits_2_on_bad_input
def bench_intent_cmd(
    rows: Annotated[int, typer.Option(help="evidence rows for the batched numpy run")] = 1_000_000,
    pyagrum_rows: Annotated[int, typer.Option(help="rows for the pyAgrum loop")] = 2000,
) -> None:
    """pyAgrum LazyPropagation vs batched numpy posteriors per second (numpy last)."""
    from socialdrive.bench.posterior import run_bench

    if rows < 1 or pyagrum_rows < 1:
        raise ValueError("--rows and --pyagrum-rows must be >= 1")
    r = run_bench(pyagrum_rows=pyagrum_rows, numpy_rows=rows)
    typer.echo(f"max_abs_diff={r.max_abs_diff:.3g} over {r.pyagrum_rows} rows")
    typer.echo(f"speedup={r.speedup:.1f}")
    typer.echo(f"pyagrum_posteriors_per_s={r.pyagrum_per_s:.0f}")
    typer.echo(f"numpy_posteriors_per_s={r.numpy_per_s:.0f}")
