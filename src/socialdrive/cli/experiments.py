"""CLI commands of the experiment: train, evaluate, reproduce, bench train (thin)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from socialdrive.agents.methods import ABLATIONS, EXTENSIONS, PAPER_METHODS
from socialdrive.cli.apps import app, bench_app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.cli.options import (
    ESTIMATOR_HELP,
    MODEL_HELP,
    PRESETS_LISTED,
    env_config_overrides,
    packaged_or_path,
)


def _names(methods) -> str:
    return ", ".join(m.name for m in methods)


#: the methods' help, from the methods' table
METHODS_HELP = (f"{_names(PAPER_METHODS)} (ablations: {_names(ABLATIONS)}; extensions: "
                f"{_names(EXTENSIONS)})")
MethodOpt = Annotated[str, typer.Option("--method", help=METHODS_HELP)]
BackendOpt = Annotated[str, typer.Option("--backend", help="simulator backend: batch (numpy, "
                                                         "fast) or highway (highway-env)")]
ModelOpt = Annotated[Path | None, typer.Option(
    "--model", callback=packaged_or_path,
    help=f"intention model of a DQN-YI method: {MODEL_HELP} (default: the method's packaged "
         f"one, of its feature set: paper+res for DQN-YI+RES)")]
HpOpt = Annotated[str | None, typer.Option("--hp", help="JSON object of hyperparameter "
                                                        "overrides (Table I is the default)")]
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="write the new outputs even when they drop rows, runs or files the "
                    "folder's earlier outputs hold (the message says which)")]


@contextmanager
def _exits_130_on_ctrl_c(how_to_continue: str) -> Iterator[None]:
    """Ctrl-C (SIGINT): `interrupted: ...` on stderr and exit code 130 (128 + SIGINT), no
    traceback; the runs were left resumable (`train.Interrupted` says where it stopped)."""
    try:
        yield
    except KeyboardInterrupt as exc:
        where = f"{exc}; " if str(exc) else ""
        typer.echo(f"interrupted: {where}{how_to_continue}", err=True)
        raise typer.Exit(code=130) from None


def _check_folder(option: str, folder: Path) -> None:
    """A ValueError when `folder`, or the nearest of its parents that exists, is not a folder
    (a file): a folder of outputs that could not be made."""
    p = folder
    while not p.exists() and p.parent != p:
        p = p.parent
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option} {folder} is a file; give a folder" if p == folder else
                         f"{option} {folder}: {p} is a file, not a folder")


def _hp(hp_json: str | None):
    from socialdrive.agents.hyperparams import TABLE_I, hidden_tuple

    if not hp_json:
        return TABLE_I
    try:
        changes = json.loads(hp_json)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--hp is not valid JSON: {exc.msg}") from exc
    if not isinstance(changes, dict):
        raise ValueError("--hp must be a JSON object, e.g. '{\"learning_starts\": 500}'")
    try:
        if "hidden" in changes:
            changes["hidden"] = hidden_tuple(changes["hidden"])
        return TABLE_I.replace(**changes)
    except ValueError as exc:
        raise ValueError(f"--hp: {exc}") from exc


@app.command("train")
@exits_2_on_bad_input
def train_cmd(
    method: MethodOpt,
    seed: Annotated[int, typer.Option(help="training seed")] = 0,
    episodes: Annotated[int, typer.Option(help="training episodes")] = 5000,
    num_envs: Annotated[int, typer.Option("--num-envs", help="environments in lockstep")] = 8,
    backend: BackendOpt = "batch",
    out: Annotated[Path, typer.Option(help="runs folder")] = Path("runs"),
    checkpoint_every: Annotated[int, typer.Option("--checkpoint-every", help="episodes")] = 250,
    resume: Annotated[bool, typer.Option("--resume", help="continue from the checkpoint")] = False,
    model: ModelOpt = None,
    hp: HpOpt = None,
    config: Annotated[str | None, typer.Option(help="JSON object of env config overrides")] = None,
    seeds: Annotated[str | None, typer.Option(
        "--seeds", help="several seeds trained as one group in one process, e.g. 0,1,2 or 0-9 "
                        "(batch backend; each seed's run folder as --seed writes it)")] = None,
    update: Annotated[str, typer.Option(
        "--update", help="the gradient update: jax (the DQN family's batched trainer: the "
                         "seeds of a group in one call), torch (DQNAgent.update), or auto: jax "
                         "for the DQN family, torch for A2C; with --resume, the run's own")
                     ] = "auto",
) -> None:
    """Train one method with one seed (or several as one group); checkpoints, episode CSV,
    TensorBoard scalars."""
    from socialdrive.runs.train import TrainSettings, default_update, train_group

    chosen = [seed] if seeds is None else _seed_list(seeds)
    if update == "auto":
        update = default_update(method, out, chosen[0] if resume else None)
    group = [TrainSettings(method, seed=k, episodes=episodes, num_envs=num_envs,
                           backend=backend, checkpoint_every=checkpoint_every,
                           env_config=env_config_overrides(None, config), hp=_hp(hp),
                           model=str(model) if model else None, update=update)
             for k in chosen]
    with _exits_130_on_ctrl_c("rerun the same command with --resume to continue"):
        results = train_group(group, out, resume=resume, require_run=resume)
    for result in results:
        files = result.files
        if result.status == "done before":
            typer.echo(f"{files.dir}: already trained ({episodes} episodes); policy "
                       f"{files.policy}")
        else:
            typer.echo(f"wrote {files.policy}")
        typer.echo(f"episode log {files.episodes}")


def _seed_list(text: str) -> list[int]:
    """--seeds "0,1,2" or "0-9" (both ends included): the seeds, in order."""
    out: list[int] = []
    try:
        for part in (p.strip() for p in text.split(",") if p.strip()):
            lo, sep, hi = part.partition("-")
            out += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    except ValueError:
        raise ValueError(f"--seeds {text!r}: give seeds as 0,1,2 or 0-9") from None
    if not out:
        raise ValueError(f"--seeds {text!r}: no seed given")
    return out


@app.command("evaluate")
@exits_2_on_bad_input
def evaluate_cmd(
    method: MethodOpt,
    policy: Annotated[Path | None, typer.Option(
        "--policy", help="policy.pt (of a run folder: the evaluation is written beside it) or "
                         "checkpoint.pt; or a policy of your own: module:attribute (a callable "
                         "obs -> actions, an SB3 model or an agent; attribute() for a factory) "
                         "or an SB3 model's .zip, seeing --method's observation")] = None,
    run: Annotated[Path | None, typer.Option(
        "--run", help="a run folder: evaluate its policy.pt and write its evaluation")] = None,
    episodes: Annotated[int, typer.Option(help="greedy evaluation episodes")] = 5000,
    num_envs: Annotated[int, typer.Option("--num-envs")] = 100,
    backend: BackendOpt = "batch",
    model: ModelOpt = None,
    out: Annotated[Path | None, typer.Option(help="also write the summary as JSON")] = None,
    config: Annotated[str | None, typer.Option(
        help="JSON object of env config overrides (--policy only: a run folder's policy is "
             "evaluated in the world it was trained in)")] = None,
    estimator: Annotated[str | None, typer.Option(
        "--estimator", help=f"with --policy and a DQN-YI method: the intention estimator whose "
                            f"P(yield) the policy sees ({ESTIMATOR_HELP}); nothing is written "
                            f"into a run folder")] = None,
) -> None:
    """Evaluate a saved policy on the evaluation seeds; print the metrics with 95 % intervals.

    The policy of a run folder is evaluated through the same path as `reproduce`, in the
    world it was trained in (its run.json's env config and intention model): its evaluation is
    written into the run folder (eval_<backend>.json), cached by the policy file's sha256 and
    the settings, so `socialdrive table` reads it."""
    from socialdrive.agents.methods import check_policy_method, get_method, load_agent
    from socialdrive.atomic import atomic_write_text
    from socialdrive.outputs import check_outputs
    from socialdrive.runs.envs import make_method_env
    from socialdrive.runs.evaluate import evaluate_policy, summarise
    from socialdrive.runs.folder import RunFiles
    from socialdrive.runs.job import EvalSettings, evaluate_run
    from socialdrive.runs.run import Run

    if (policy is None) == (run is None):
        raise ValueError("give one of --policy (a policy file) and --run (a run folder)")
    if estimator is not None and run is not None:
        raise ValueError("--estimator: a run folder is evaluated with its own P(yield); give "
                         "--policy FILE --estimator SPEC (nothing is written into the run)")
    own = None
    if estimator is not None:
        from socialdrive.agents.estimators import load_estimator

        own = load_estimator(estimator)
    if policy is not None and _is_external(policy):
        _evaluate_external(str(policy), method, episodes, num_envs, backend, model, out, config,
                           own)
        return
    files = RunFiles.at(run if run is not None else policy.parent)  # type: ignore[union-attr]
    if run is not None:
        policy = files.policy
    assert policy is not None
    in_run = (files.is_run() and policy.resolve() == files.policy.resolve()
              and own is None)
    if run is not None and not in_run:
        raise ValueError(f"--run {run}: not a run folder (no {files.manifest.name})")
    check_outputs({"--out": out}, {"--policy": policy, "--model": model})
    meth = get_method(method)
    agent = load_agent(policy)
    check_policy_method(agent, meth, policy)
    model_path = str(model) if model else None
    env_config = env_config_overrides(None, config)
    if in_run:  # the world and the model the run was trained in
        if config is not None:
            raise ValueError(f"--config: {files.dir} is evaluated in the world it was trained "
                             f"in (its run.json); evaluate --policy {files.policy} for another")
        trained = Run(files, meth.name).settings
        env_config = dict(trained.get("env_config") or {})
        model_path = model_path or trained.get("model")
    probe = make_method_env(meth, 1, backend, env_config, model_path, estimator=own)
    try:  # the observation this method gives: a policy of another observation is refused
        check_policy_method(agent, meth, policy, probe.single_observation_space.shape)
    finally:
        probe.close()
    with _exits_130_on_ctrl_c("nothing was written"):
        if in_run:
            result = evaluate_run(Run(files, meth.name),
                                  EvalSettings(episodes, num_envs, backend,
                                               env_config=env_config),
                                  model_path, progress=True, load=lambda: agent)
            summary = result["summary"]
        else:
            if own is not None:  # (the probe reset it for one env; the evaluation's own)
                own = load_estimator(estimator)
            summary = summarise(evaluate_policy(agent, method, episodes, num_envs, backend,
                                                env_config, model_path, progress=True,
                                                estimator=own))
    for m in ("collision_rate", "success_rate", "neither_rate"):
        typer.echo(f"{m}={summary[m]:.4f} [{summary[m + '_lo']:.4f}, {summary[m + '_hi']:.4f}]")
    for m in ("avg_reward", "avg_speed"):
        typer.echo(f"{m}={summary[m]:.3f} [{summary[m + '_lo']:.3f}, {summary[m + '_hi']:.3f}]")
    if in_run:
        typer.echo(f"evaluation of {policy} (sha256 {result['settings']['policy_sha256'][:12]}) "
                   f"in {files.eval_file(backend)}")
    else:
        typer.echo(f"{policy} is not a run folder's policy file: nothing written into a run "
                   f"folder")
    if out:
        atomic_write_text(out, json.dumps(summary, indent=1) + "\n")
        typer.echo(f"wrote {out}")


def _is_external(policy: Path) -> bool:
    """A --policy of the user's own: an SB3 .zip, or module:attribute (not a file here)."""
    text = str(policy)
    return text.endswith(".zip") or (":" in text and not policy.exists())


def _evaluate_external(spec: str, method: str, episodes: int, num_envs: int, backend: str,
                       model: Path | None, out: Path | None, config: str | None,
                       estimator=None) -> None:
    """`evaluate --policy module:attribute|model.zip`: the project's evaluation episodes,
    printed as a run's are; nothing is written into a run folder."""
    from socialdrive.atomic import atomic_write_text
    from socialdrive.outputs import check_outputs
    from socialdrive.runs.external import load_policy_spec, score

    check_outputs({"--out": out}, {"--model": model})
    policy = load_policy_spec(spec)
    with _exits_130_on_ctrl_c("nothing was written"):
        summary = score(policy, None, episodes, num_envs, backend,
                        env_config_overrides(None, config), method,
                        str(model) if model else None, progress=True, estimator=estimator)
    for m in ("collision_rate", "success_rate", "neither_rate"):
        typer.echo(f"{m}={summary[m]:.4f} [{summary[m + '_lo']:.4f}, {summary[m + '_hi']:.4f}]")
    for m in ("avg_reward", "avg_speed"):
        typer.echo(f"{m}={summary[m]:.3f} [{summary[m + '_lo']:.3f}, {summary[m + '_hi']:.3f}]")
    typer.echo(f"{spec}: a policy of your own, seeing {method}'s observation; nothing written "
               f"into a run folder")
    if out:
        atomic_write_text(out, json.dumps(summary, indent=1) + "\n")
        typer.echo(f"wrote {out}")


@app.command("reproduce")
@exits_2_on_bad_input
def reproduce_cmd(
    quick: Annotated[bool, typer.Option("--quick", help="small budgets: minutes, not hours "
                                                        "(and 1 seed, unless --protocol)")] = False,
    seeds: Annotated[int | None, typer.Option(help="training seeds per method")] = None,
    jobs: Annotated[int, typer.Option(help="runs in parallel processes")] = 2,
    group: Annotated[int | None, typer.Option(
        "--group", help="seeds of one method trained together in one process (our training "
                        "loop; batch backend): each seed's run as alone, the env's cost "
                        "shared (default: 10 with the JAX update, else 1)")] = None,
    update: Annotated[str, typer.Option(
        "--update", help="the DQN family's gradient update: jax (the batched trainer: the "
                         "seeds of a --group in one call), torch (DQNAgent.update; other "
                         "numbers than jax's), or auto: the one --out's protocol.json records, "
                         "jax for a new folder")] = "auto",
    out: Annotated[Path, typer.Option(help="results folder")] = Path("results"),
    methods: Annotated[str | None, typer.Option(
        help=f"comma-separated subset of the methods: {METHODS_HELP}")] = None,
    train_episodes: Annotated[int | None, typer.Option("--train-episodes")] = None,
    eval_episodes: Annotated[int | None, typer.Option("--eval-episodes")] = None,
    checkpoint_every: Annotated[int | None, typer.Option(
        "--checkpoint-every", help="episodes between a run's checkpoints (default 250, 50 with "
                                   "--quick)")] = None,
    backend: BackendOpt = "batch",
    num_envs: Annotated[int, typer.Option("--num-envs", help="training envs in lockstep")] = 8,
    model: ModelOpt = None,
    ablations: Annotated[bool, typer.Option("--ablations", help="also DQN-history, DQN-oracle, "
                                                              "DQN-YI-ngsim")] = False,
    sb3: Annotated[bool | None, typer.Option("--sb3/--no-sb3", help="the SB3 DQN check row "
                                                                  "(default: on)")] = None,
    highway_check: Annotated[bool, typer.Option(
        "--highway-check/--no-highway-check",
        help="re-evaluate each method's best and worst seed on highway-env")] = True,
    preset: Annotated[str | None, typer.Option(
        help=f"scenario preset of every training and evaluation env ({PRESETS_LISTED}); "
             "--config is laid over it")] = None,
    config: Annotated[str | None, typer.Option(
        help="JSON object of env config overrides, for training and evaluation")] = None,
    protocol: Annotated[str | None, typer.Option(
        "--protocol", help="a pre-registered protocol (studies.learners.protocols; a name it "
                           "does not know is refused with the list): sets the preset, the "
                           "methods and each method's seeds")] = None,
    seeds_for: Annotated[list[str] | None, typer.Option(
        "--seeds-for", help="METHOD=N: N seeds for METHOD (repeatable; 'SB3 DQN=N' for the "
                            "SB3 check)")] = None,
    only_seeds: Annotated[str | None, typer.Option(
        "--only-seeds", help="A-B: run only seeds A to B of every method (a piece)")] = None,
    max_runs: Annotated[int | None, typer.Option(
        "--max-runs", help="run at most N jobs not finished before, then stop (resumable): runs "
                     "first, then the highway-env check's evaluations")
                        ] = None,
    executor: Annotated[str, typer.Option(
        "--executor", help="process (processes on this machine, --jobs at a time) or ray (Ray "
                           "tasks: a local Ray of --jobs CPUs, or the cluster at --address)")
                        ] = "process",
    address: Annotated[str | None, typer.Option(
        "--address", help="with --executor ray: the Ray cluster's address (host:port, auto); "
                          "its nodes must mount the results folder at the same path")] = None,
    force: ForceOpt = False,
) -> None:
    """Train and evaluate every method over seeds; write Table II, H1-H3, reward curves, case
    studies. Resumable: the same command continues (finished runs are reused). One command at
    a time per --out; a rerun that would drop rows or runs the folder's outputs hold (fewer
    seeds or methods) is refused unless --force."""
    from socialdrive.runs.executors import check_executor
    from socialdrive.studies.learners.protocols import parse_seed_range, parse_seeds_for
    from socialdrive.studies.learners.reproduce import (
        QUICK,
        ReproduceSettings,
        protocol_settings,
        reproduce,
    )

    _check_folder("--out", out)  # before any job process or Ray starts
    check_executor(executor, address)
    per_method = parse_seeds_for(seeds_for or [])
    piece = parse_seed_range(only_seeds) if only_seeds is not None else None
    kw = dict(QUICK) if quick else {}
    for name, v in (("seeds", seeds), ("train_episodes", train_episodes),
                    ("eval_episodes", eval_episodes), ("checkpoint_every", checkpoint_every)):
        if v is not None:
            kw[name] = v
    common = dict(out=out, jobs=jobs, backend=backend, num_envs=num_envs,
                  model=str(model) if model else None, highway_check=highway_check,
                  group=group, update=update)
    if protocol is not None:
        from socialdrive.studies.learners.protocols import get_protocol

        p = get_protocol(protocol)
        given = [opt for opt, v in (("--seeds", seeds), ("--methods", methods),
                                    ("--preset", preset), ("--sb3/--no-sb3", sb3)) if v is not None]
        if ablations:
            given.append("--ablations")
        if given:
            raise ValueError(f"--protocol {protocol} sets the preset, the methods and the seeds: "
                             f"drop {', '.join(given)} (--seeds-for METHOD=N changes one "
                             f"method's seeds)")
        kw.pop("seeds", None)  # --quick's one seed: the protocol's counts stand
        user = env_config_overrides(None, config)
        if user.get("preset", p.preset) != p.preset:
            raise ValueError(f"--protocol {protocol} is on preset {p.preset}, not "
                             f"{user['preset']!r} (--config)")
        settings = protocol_settings(protocol, per_method,
                                     env_config=env_config_overrides(p.preset, config),
                                     **common, **kw)
    else:
        if methods:
            kw["methods"] = tuple(m.strip() for m in methods.split(",") if m.strip())
        settings = ReproduceSettings(ablations=ablations, sb3=True if sb3 is None else sb3,
                                     env_config=env_config_overrides(preset, config),
                                     seeds_for=per_method, **common, **kw)
    with _exits_130_on_ctrl_c("rerun the same command to continue (finished runs and "
                              "evaluations are reused, the others resume from their checkpoint)"):
        reproduce(settings, log=typer.echo, executor=executor, address=address,
                  only_seeds=piece, max_runs=max_runs, force=force)


@app.command("table")
@exits_2_on_bad_input
def table_cmd(
    runs: Annotated[Path, typer.Option("--runs", help="results folder holding runs/ (as "
                                                     "`reproduce --out`)")],
    out: Annotated[Path, typer.Option(help="folder for table2.csv/.md (and ablations.*)")],
    backend: BackendOpt = "batch",
    force: ForceOpt = False,
) -> None:
    """Table II (and the ablations) from the run folders on disk: no training, no evaluation.
    Holds --out's lock (one writer per results folder); refuses, unless --force, tables that
    would drop rows or hypotheses --out holds."""
    from socialdrive.runs.folder import ResultsFiles
    from socialdrive.studies.learners.table import write_run_tables

    for note in write_run_tables(runs, out, backend, force=force, log=typer.echo):
        typer.echo(note)
    files = ResultsFiles(out)
    typer.echo(f"wrote {files.table2_csv}, {files.table2_md}"
               + (f", {files.ablations_csv}, {files.ablations_md}"
                  if files.ablations_csv.is_file() else ""))


@app.command("endpoints")
@exits_2_on_bad_input
def endpoints_cmd(
    results: Annotated[Path, typer.Option("--results", help="a results folder of reproduce "
                                                            "(its runs/ and protocol.json)")],
    scripted: Annotated[bool, typer.Option(
        "--scripted/--no-scripted", help="also the scripted reference policies (the VOI "
                                         "study's, the look-ahead planners included)")] = True,
) -> None:
    """Every evaluated run's endpoints on its folder's evaluation set, the time to merge and
    the courtesy beside the rates, and the scripted policies on the same episodes; H4 (the
    blind planner's success - the best learner's). Writes endpoints.md/.csv and the figure
    endpoints.png into --results."""
    from socialdrive.provenance import provenance_header
    from socialdrive.runs.folder import ResultsFiles
    from socialdrive.studies.learners.endpoints import folder_settings, write_endpoints
    from socialdrive.studies.voi.value import SCRIPTED_ROWS, scripted_endpoints

    ev, model, runs = folder_settings(results)
    with ResultsFiles(results).lock(), \
            _exits_130_on_ctrl_c("rerun the same command: finished parts are cached"):
        done = {}
        for name in SCRIPTED_ROWS if scripted else ():
            done[name] = scripted_endpoints(name, ev, results, model)
            typer.echo(f"  {name}: success {done[name]['success_rate']:.2%}")
        paths = write_endpoints(results, runs, ev, model, done, provenance_header(), typer.echo)
    typer.echo(f"wrote {', '.join(str(p) for p in paths)}")


def _named_paths(option: str, items: list[str]) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name.strip() or not path.strip():
            raise ValueError(f"{option} {item!r}: want NAME=PATH")
        if name.strip() in out:
            raise ValueError(f"{option}: {name.strip()!r} given twice")
        out[name.strip()] = Path(path.strip())
    return out


@app.command("compare")
@exits_2_on_bad_input
def compare_cmd(
    results: Annotated[list[str], typer.Option(
        "--results", help="NAME=FOLDER: a preset's results folder (`reproduce --out`); "
                          "repeat, in the order of the columns")],
    out: Annotated[Path, typer.Option(help="folder for README.md, seed_spread.png, "
                                           "reward_curves.png")],
    voi: Annotated[list[str] | None, typer.Option(
        "--voi", help="NAME=CSV: the preset's `socialdrive voi --csv` file")] = None,
    force: ForceOpt = False,
) -> None:
    """The presets' Table II side by side with the paper's, their value of information, each
    preset's hypotheses (H1-H3; H1-H5 on us101), its highway-env check taken together, the
    per-seed spread and the reward curves (from the folders on disk; nothing is trained).
    Every input is read before anything is written; all the files are written or none."""
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import command_line, git_revision
    from socialdrive.runs.folder import ResultsFiles
    from socialdrive.studies.learners.compare import FILES, read_preset, write_compare

    folders = _named_paths("--results", results)
    vois = _named_paths("--voi", voi or [])
    unknown = sorted(set(vois) - set(folders))
    if unknown:
        raise ValueError(f"--voi {unknown}: no --results of that name")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    for name, folder in folders.items():
        if out.resolve() == folder.resolve():
            raise ValueError(f"--out {out} is the results folder of {name}: an output never "
                             f"overwrites an input (its README.md)")
    check_outputs({f"--out ({f})": out / f for f in FILES},
                  {f"--voi {k}": v for k, v in vois.items()})
    header = f"command: `{command_line()}`  \nrevision: `{git_revision()}`"
    with ResultsFiles(out).lock():  # one writer of --out, from the first read to the last write
        presets = [read_preset(n, f, vois.get(n)) for n, f in folders.items()]
        written, removed = write_compare(presets, out, header, force=force)
    for path in written:
        typer.echo(f"wrote {path}")
    for path in removed:
        typer.echo(f"removed {path} (of an earlier comparison; this one does not draw it: no "
                   f"preset has runs of DQN, DQN-YI or DQN-oracle)")


@bench_app.command("train")
@exits_2_on_bad_input
def bench_train_cmd(
    method: Annotated[str, typer.Option("--method")] = "DQN",
    transitions: Annotated[int, typer.Option(help="transitions to train for")] = 3000,
    num_envs: Annotated[int, typer.Option("--num-envs")] = 1,
    backend: BackendOpt = "batch",
    model: ModelOpt = None,
    groups: Annotated[str | None, typer.Option(
        "--groups", help="e.g. 1,5,10,20: instead, the per-seed CPU cost of S seeds trained as "
                         "one group with the JAX update against today's trainer (one seed, "
                         "torch), each S in one run; --num-envs per seed (default there 8)")] = None,
) -> None:
    """A short training run: env steps/s and gradient updates/s, measured in one run; with
    --groups the per-seed cost of training seeds as one group (last line speedup_per_seed)."""
    from socialdrive.bench.train import bench_groups, bench_train

    if groups is not None:
        try:
            sizes = tuple(int(x) for x in groups.split(",") if x.strip())
        except ValueError:
            raise ValueError(f"--groups {groups!r}: give group sizes, e.g. 1,5,10,20") from None
        for line in bench_groups(method, transitions, sizes,
                                 num_envs if num_envs != 1 else 8):
            typer.echo(line)
        return
    for line in bench_train(method, transitions, num_envs, backend,
                            str(model) if model else None):
        typer.echo(line)


@bench_app.command("update")
@exits_2_on_bad_input
def bench_update_cmd(
    updates: Annotated[int, typer.Option(help="timed updates per variant")] = 2000,
    warmup: Annotated[int, typer.Option(help="untimed updates first (the compile)")] = 20,
    threads: Annotated[int, typer.Option(help="torch threads")] = 1,
    variants: Annotated[str, typer.Option(
        help="comma-separated: eager, compile-loss, compile-loss+adam, compile-net")
                        ] = "eager,compile-loss,compile-loss+adam,compile-net",
    seed: Annotated[int, typer.Option(help="the agents' seed (weights, memory, batches)")] = 0,
    rounds: Annotated[int, typer.Option(help="interleaved timed blocks per variant")] = 10,
    batched: Annotated[str | None, typer.Option(
        "--batched", help="instead of the torch.compile variants: torch's update against the "
                          "JAX update over S seeds at once, e.g. S1,S5,S10,S20 (--updates per "
                          "seed, --warmup ignored)")] = None,
    k: Annotated[int, typer.Option(
        "--k", help="with --batched: updates per JAX call (one vector step of k envs)")] = 8,
) -> None:
    """The DQN update with and without torch.compile, in one run: updates/s, ratios, warm-up,
    and the parameters' largest difference from the eager update after the same batches.
    With --batched: the per-seed cost of torch's update and of the JAX update over S seeds."""
    from socialdrive.bench.update import bench_update, format_lines

    if batched is not None:
        from socialdrive.bench.update import bench_batched, format_batched_lines, parse_sizes

        for line in format_batched_lines(bench_batched(parse_sizes(batched), updates, k,
                                                       rounds, threads, seed)):
            typer.echo(line)
        return
    names = tuple(v.strip() for v in variants.split(",") if v.strip())
    for line in format_lines(bench_update(names, updates, warmup, threads, seed,
                                          rounds=rounds)):
        typer.echo(line)


@bench_app.command("protocol")
@exits_2_on_bad_input
def bench_protocol_cmd(
    runs: Annotated[Path, typer.Option(
        "--runs", help="committed 5000-episode run folders (<method>/seed<k>/run.json)")
                    ] = Path("results/runs"),
    short_episodes: Annotated[int, typer.Option(
        "--short-episodes", help="episodes of the short training runs per preset")] = 300,
    eval_episodes: Annotated[int, typer.Option(
        "--eval-episodes", help="episodes of the short batch evaluations")] = 500,
    highway_episodes: Annotated[int, typer.Option(
        "--highway-episodes", help="episodes of the short highway-env evaluations")] = 32,
    machines: Annotated[str, typer.Option(help="comma-separated machine counts")] = "1,4,16",
    trainer: Annotated[str, typer.Option(
        "--trainer", help="jax (reproduce's default: the batched trainer, --group seeds per "
                          "job, the highway-env check sized by power) or torch (one run per "
                          "job, the check as long as the evaluation)")] = "jax",
    group: Annotated[int, typer.Option(
        "--group", help="with --trainer jax: seeds of a method per job")] = 10,
) -> None:
    """The pre-registered protocols: their runs (counted by reproduce's own job list), the time of a run
    (committed logs, scaled by short runs measured here; with the batched trainer, by a short
    group of seeds), CPU-hours and the wall clock on N machines of 2 cores."""
    from socialdrive.bench.protocol_cost import format_lines, protocol_cost

    try:
        ns = tuple(int(n) for n in machines.split(","))
    except ValueError:
        raise ValueError(f"--machines {machines!r}: comma-separated integers, e.g. 1,4,16"
                         ) from None
    for line in format_lines(protocol_cost(runs, short_episodes=short_episodes,
                                           eval_episodes=eval_episodes,
                                           highway_episodes=highway_episodes, machines=ns,
                                           trainer=trainer, group=group)):
        typer.echo(line)


@app.command("compare-arms")
@exits_2_on_bad_input
def compare_arms_cmd(
    reference: Annotated[Path, typer.Option("--reference", help="the reference results folder "
                                                                "(its runs/)")],
    runs: Annotated[Path, typer.Option("--runs", help="the other arm's results folder")],
    method: MethodOpt,
    out: Annotated[Path, typer.Option("--out", help="the comparison (markdown)")],
    backend: BackendOpt = "batch",
    reference_method: Annotated[str | None, typer.Option(
        "--reference-method", help="the reference folder's method, when not --method (a "
        "follow-up against an arm of record: its Welch p, Holm over the two endpoints and the "
        "pre-registered rule's verdict)")] = None,
) -> None:
    """Two arms of one method (e.g. two trainers), or of two methods in two folders: each arm's
    mean success and collision rate over its seeds (95 % t), their Welch difference and p
    (Holm over the two), and whether the second arm's mean lies inside the reference's
    interval."""
    from socialdrive.agents.methods import get_method
    from socialdrive.atomic import atomic_write_text
    from socialdrive.outputs import check_outputs
    from socialdrive.provenance import provenance_header
    from socialdrive.studies.learners.arms import arms_markdown, compare_arms

    if out.suffix.lower() != ".md":
        raise ValueError(f"--out {out}: give a .md file name")
    check_outputs({"--out": out}, {})
    if reference_method is not None:
        get_method(reference_method)  # a known method, named if not
    rows, seeds_a, seeds_b = compare_arms(reference, runs, method, backend, reference_method)
    text = arms_markdown(rows, reference, runs, method, (seeds_a, seeds_b), provenance_header(),
                         reference_method)
    atomic_write_text(out, text)
    typer.echo(text)
    typer.echo(f"wrote {out}")
