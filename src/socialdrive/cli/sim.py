"""CLI commands of the simulator: simulate, demo, bench env, bench obs, bench parity."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from socialdrive.cli.apps import app, bench_app
from socialdrive.cli.errors import exits_2_on_bad_input
from socialdrive.cli.options import (
    CONFIG_HELP,
    MODEL_HELP,
    POLICIES_LISTED,
    PRESETS_LISTED,
    env_config_overrides,
    packaged_or_path,
)
from socialdrive.outputs import check_outputs
from socialdrive.studies.learners.names import CASE_METHODS

CASE_METHODS_TEXT = ", ".join(CASE_METHODS)


@app.command()
@exits_2_on_bad_input
def simulate(
    preset: str = typer.Option(None, help=f"scenario preset: {PRESETS_LISTED}"),
    policy: str = typer.Option("merge", help=f"scripted AV policy: {POLICIES_LISTED}"),
    out: Path = typer.Option(None, help="video of the episode (.gif or .mp4)"),
    csv: Path = typer.Option(None, help="CSV of every vehicle's state per frame (default: beside --out)"),
    seed: int = typer.Option(0, help="episode seed (the first one with --episodes)"),
    episodes: int = typer.Option(1, min=1, help="more than 1: print outcome rates instead of a video"),
    config: str = typer.Option(None, help=CONFIG_HELP),
    backend: str = typer.Option(
        None, help="batch or highway; default: batch for outcome rates, highway for one recorded episode"),
    frames: Path = typer.Option(
        None, help="batch: also write the labelled interactions (frames table for `intent fit`)"),
) -> None:
    """Play the lane change with a scripted policy; write a video and a CSV; print the outcome."""
    import gymnasium as gym
    import numpy as np

    import socialdrive  # noqa: F401
    from socialdrive.sim.constants import ENV_ID
    from socialdrive.sim.highway.policies import make_policy
    from socialdrive.sim.outcome_rates import format_rates, run_many, summarise
    from socialdrive.sim.recording import check_video_path, record_episode

    overrides = env_config_overrides(preset, config)
    make_policy(policy)  # validate the name before any work
    if seed < 0:
        raise ValueError(f"--seed {seed}: allowed integers >= 0")
    if backend not in (None, "batch", "highway"):
        raise ValueError(f"--backend {backend!r}; allowed: batch, highway")
    if backend is None:
        backend = "batch" if episodes > 1 else "highway"
    if out is not None and csv is None and backend == "highway" and episodes == 1:
        csv = out.with_suffix(".csv")  # the CSV goes beside the video
    check_outputs({"--out": out, "--csv": csv, "--frames": frames})
    if out is not None:
        check_video_path(out, "--out")
    if backend == "batch":
        from socialdrive.sim.batch.episodes import run_batch_episodes

        if out is not None or csv is not None:
            raise ValueError("--out and --csv record one episode on --backend highway "
                             "(the batch backend does not render)")
        outcomes = run_batch_episodes(policy, episodes, config=overrides, seed=seed)
        typer.echo(format_rates(summarise(outcomes),
                                title=f"policy={policy} episodes={episodes} backend=batch seed={seed} (%, Wilson 95 %)"))
        if frames is not None:
            from socialdrive.sim.batch.interactions import record_batch_interactions
            from socialdrive.sim.interactions import write_table

            table = record_batch_interactions(episodes, policy, seed, overrides).frames
            write_table(table, frames)
            typer.echo(f"wrote {frames}: {table['case_id'].nunique()} lane-change cases, {len(table)} frames")
        return
    if frames is not None:
        raise ValueError("--frames (labelled interactions) needs --backend batch")
    if episodes > 1:
        outcomes = run_many(lambda s: make_policy(policy, seed=s), range(seed, seed + episodes),
                            config=overrides)
        typer.echo(format_rates(summarise(outcomes),
                                title=f"policy={policy} episodes={episodes} backend=highway seeds={seed}..{seed + episodes - 1} (%, Wilson 95 %)"))
        return
    env = gym.make(ENV_ID, config=overrides, render_mode="rgb_array" if out else None)
    o = record_episode(env, make_policy(policy, seed=seed), seed=seed, video=out, csv=csv)
    scen = env.unwrapped.scenario
    per_tv = {k: np.atleast_1d(scen[k]) for k in ("tv_intention", "tv_svo_deg", "tv_gap", "tv_speed")}
    for j in range(len(per_tv["tv_gap"])):  # one line per TV of a stream
        typer.echo(f"TV{j if j else ''}: {per_tv['tv_intention'][j]} (SVO {per_tv['tv_svo_deg'][j]:.0f} "
                   f"deg), {per_tv['tv_gap'][j]:.1f} m behind at {per_tv['tv_speed'][j]:.1f} m/s")
    for path in (out, csv):
        if path is not None:
            typer.echo(f"wrote {path}")
    merged = "in front of the TV" if o.merged_ahead_of_tv else "behind the TV"
    detail = f", merged {merged}" if o.lane_change_completed else ""
    typer.echo(f"outcome: {o.outcome}{detail}; return {o.episode_return:.2f}, "
               f"{o.steps} steps, mean speed {o.avg_speed:.1f} m/s")


@app.command()
@exits_2_on_bad_input
def demo(
    out: Path = typer.Option(Path("results/demo"), help="output folder"),
    episodes: int = typer.Option(200, min=2, help="episodes per policy for the outcome rates"),
) -> None:
    """The paper's two case studies as GIFs, and the outcome rates of the demo's scripted
    policies on highway-env."""
    import gymnasium as gym

    import socialdrive  # noqa: F401
    from socialdrive.atomic import atomic_write_text
    from socialdrive.provenance import provenance_header
    from socialdrive.sim.constants import ENV_ID
    from socialdrive.sim.highway.policies import make_policy
    from socialdrive.sim.outcome_rates import format_rates, run_many, summarise
    from socialdrive.sim.policies import POLICIES
    from socialdrive.sim.recording import record_episode

    cases = ("paper-case-1", "paper-case-2")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    check_outputs({f"--out {out}/{name}": out / name
                   for name in [f"{c}.{ext}" for c in cases for ext in ("gif", "csv")]
                   + ["outcome_rates.txt"]})
    out.mkdir(parents=True, exist_ok=True)
    for case in cases:
        env = gym.make(ENV_ID, config={"preset": case}, render_mode="rgb_array")
        o = record_episode(env, make_policy("merge"), seed=0, video=out / f"{case}.gif",
                           csv=out / f"{case}.csv")
        typer.echo(f"{case} ({env.unwrapped.scenario['tv_intention']} TV), merge policy: "
                   f"{o.outcome}; wrote {out / (case + '.gif')}")
    tables = []
    for policy in POLICIES:
        outcomes = run_many(lambda s, p=policy: make_policy(p, seed=s), range(episodes))
        tables.append(format_rates(summarise(outcomes),
                                   title=f"policy={policy}, {episodes} episodes, seeds 0..{episodes - 1} (%, Wilson 95 %)"))
        typer.echo(tables[-1])
    atomic_write_text(out / "outcome_rates.txt",
                      provenance_header() + "\n" + "\n\n".join(tables) + "\n")
    typer.echo(f"wrote {out / 'outcome_rates.txt'}")


@bench_app.command("env")
@exits_2_on_bad_input
def bench_env(
    backends: str = typer.Option("highway,batch", help="comma-separated: highway, batch"),
    num_envs: int = typer.Option(1024, min=1, help="environments per vector env"),
    batch_steps: int = typer.Option(300, min=2, help="vector steps timed on the batch backend"),
    highway_steps: int = typer.Option(3, min=2, help="vector steps timed on the highway backend"),
    seed: int = typer.Option(0),
    preset: str = typer.Option(None, help=f"the env preset benchmarked, one of {PRESETS_LISTED} "
                               "(default: the default scenario)"),
    config: str = typer.Option(None, help="JSON object of env config overrides, e.g. '{\"tv_count\": 4}'"),
) -> None:
    """Env steps/s and memory per env of the backends; the last line is speedup=batch/highway."""
    from socialdrive.bench.env import bench_backends
    from socialdrive.sim.vector import BACKENDS

    overrides = env_config_overrides(preset, config)
    names = [b.strip() for b in backends.split(",") if b.strip()]
    bad = [b for b in names if b not in BACKENDS]
    if bad or not names:
        raise ValueError(f"--backends {backends!r}: allowed a comma-separated subset of {list(BACKENDS)}")
    r = bench_backends(names, num_envs, {"batch": batch_steps, "highway": highway_steps}, seed=seed,
                       config=overrides or None)
    typer.echo(f"num_envs={num_envs}")
    if overrides:
        typer.echo(f"config={json.dumps(overrides, sort_keys=True)}")
    for name in names:
        typer.echo(f"{name}_steps_per_s={r[name]['steps_per_s']:.1f}")
        typer.echo(f"{name}_bytes_per_env={r[name]['bytes_per_env']:.0f}")
    if "batch" in r and "highway" in r:
        typer.echo(f"speedup={r['batch']['steps_per_s'] / r['highway']['steps_per_s']:.1f}")


@bench_app.command("obs")
@exits_2_on_bad_input
def bench_obs(steps: int = typer.Option(2000, min=10, help="env steps per variant")) -> None:
    """Env steps/s with the numpy observation vs highway-env's stock (pandas) Kinematics."""
    import socialdrive  # noqa: F401
    from socialdrive.bench.env import bench_observation

    r = bench_observation(steps)
    typer.echo(f"numpy_observation_steps_per_s={r['fast']:.1f}")
    typer.echo(f"stock_observation_steps_per_s={r['stock']:.1f}")
    typer.echo(f"speedup_vs_stock_observation={r['speedup']:.2f}")


@bench_app.command("parity")
@exits_2_on_bad_input
def bench_parity(
    episodes: int = typer.Option(2000, min=10, help="episodes per policy and backend"),
    policies: str = typer.Option("merge,keep,random", help="comma-separated scripted policies"),
    out: Path = typer.Option(Path("results/parity.md"), help="results file (Markdown)"),
    seed: int = typer.Option(0, help="highway-env seeds seed..seed+episodes-1; the batch draws from seed"),
) -> None:
    """Collision, success and yield rates of both backends (Wilson 95 %); writes `out`."""
    import socialdrive  # noqa: F401
    from socialdrive.atomic import atomic_write_text
    from socialdrive.provenance import provenance_header
    from socialdrive.sim.backend_rates import compare_backends, format_markdown
    from socialdrive.sim.highway.policies import make_policy

    header = provenance_header()  # the revision the run starts from
    names = [p.strip() for p in policies.split(",") if p.strip()]
    for name in names:
        make_policy(name)
    results = []
    for name in names:
        results.append(compare_backends(name, episodes, seed=seed, progress=True))
        typer.echo(f"{name}: agree={results[-1]['agree']}")
    table = format_markdown(results)
    verdict = all(r["agree"] for r in results)
    text = (f"# Statistical parity of the batch and highway-env backends\n\n```\n{header}```\n\n"
            f"{episodes} episodes per policy and backend (default config). Two rates agree when "
            f"their 95 % Wilson intervals overlap.\n\n{table}\n\nall agree: {'yes' if verdict else 'NO'}\n")
    atomic_write_text(out, text)
    typer.echo(table)
    typer.echo(f"wrote {out}")


@bench_app.command("episodes")
@exits_2_on_bad_input
def bench_episodes(
    episodes: int = typer.Option(5000, min=1, help="episodes to finish"),
    policy: str = typer.Option("random", help=f"scripted policy: {POLICIES_LISTED}"),
    backend: str = typer.Option("batch", help="batch or highway"),
    num_envs: int = typer.Option(1024, min=1, help="environments stepped together"),
    seed: int = typer.Option(0),
) -> None:
    """Wall time of `episodes` episodes with P(yield) computed at every step."""
    from socialdrive.bench.posterior_in_env import fit_timing_model, time_episodes
    from socialdrive.sim.highway.policies import make_policy
    from socialdrive.sim.vector import BACKENDS

    make_policy(policy)
    if backend not in BACKENDS:
        raise ValueError(f"--backend {backend!r}; allowed: {list(BACKENDS)}")
    r = time_episodes(backend, policy, episodes, num_envs, fit_timing_model(), seed=seed)
    typer.echo(f"backend={backend} policy={policy} num_envs={num_envs} episodes={r['episodes']} "
               f"env_steps={r['env_steps']}")
    typer.echo(f"seconds={r['seconds']:.1f}")


@app.command()
@exits_2_on_bad_input
def cases(
    policy: list[Path] = typer.Option(
        None, help="trained policy (policy.pt of a run); repeat for several (--preset P). "
        "Default: results/runs/dqn-yi/seed0/policy.pt; with --preset P, seed 0 of each of "
        f"{CASE_METHODS_TEXT} that results/P/runs holds"),
    out: Path = typer.Option(Path("results"), help="folder for the .gif and .png files"),
    method: list[str] = typer.Option(
        None, help="the method each --policy was trained with, in order (default: the one "
        "recorded in the policy file, else DQN-YI)"),
    label: list[str] = typer.Option(
        None, help="title of each --policy's plots, in order (default: 'METHOD (seed K)')"),
    model: Path = typer.Option(None, callback=packaged_or_path,
                               help=f"intention model for DQN-YI: {MODEL_HELP} (default: "
                                    "its packaged one)"),
    preset: str = typer.Option(
        None, help="absent or paper: Fig. 13 and 14 (paper-case-1/-2, case1/case2 files); "
        "another preset (e.g. interactive, us101): its yielding and passing scenes by the rule of "
        "docs/case-studies.md, <scene>_<method>.gif/.png and cases.json"),
) -> None:
    """Case studies from saved policies: Fig. 13 and 14 again (as `reproduce` writes them), or
    the two scenes of a preset played by each policy."""
    from socialdrive.agents.methods import check_policy_method, get_method, load_agent
    from socialdrive.runs.folder import method_slug
    from socialdrive.studies.learners.case_studies import (
        CASE_PRESETS,
        CasePolicy,
        case_files,
        check_case_preset,
        write_cases,
        write_preset_cases,
    )

    paper = preset in (None, "paper")
    if not paper:
        check_case_preset(preset)
    if policy:
        policies = list(policy)
    elif paper:
        policies = [Path("results/runs/dqn-yi/seed0/policy.pt")]
    else:  # seed 0 of each of CASE_METHODS the preset's results folder holds
        runs = Path(f"results/{preset}/runs")
        held = [m for m in CASE_METHODS if (runs / method_slug(m)).is_dir()]
        if not set(held) - {"DQN"}:
            raise ValueError(f"{runs}: no runs of {', '.join(CASE_METHODS[:-1])}; give --policy")
        policies = [runs / method_slug(m) / "seed0" / "policy.pt" for m in held]
    if paper and len(policies) > 1:
        raise ValueError(f"--policy given {len(policies)} times: the paper's case studies "
                         f"(no --preset, or --preset paper) draw one policy")
    for option, values in (("--method", method), ("--label", label)):
        if values and len(values) != len(policies):
            raise ValueError(f"{option} given {len(values)} times for {len(policies)} --policy; "
                             f"give one per --policy, in the same order")
    for m in method or []:
        get_method(m)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file; give a folder")
    inputs = {f"--policy {p}": p for p in policies} | ({"--model": model} if model else {})

    def check_files(methods: list[str]) -> None:
        names = ([out / f"{n}.{ext}" for n in CASE_PRESETS for ext in ("gif", "png")] if paper
                 else case_files(out, methods))
        check_outputs({f"--out {out}/{n.name}": n for n in names}, inputs)

    if paper or method:
        check_files(list(method or ["DQN-YI"]))  # before reading any policy
    for p in policies:
        if not p.is_file():
            raise ValueError(f"--policy {p}: no such file")
    agents = [load_agent(p) for p in policies]
    methods = list(method or [a.method or "DQN-YI" for a in agents])
    for agent, m, p in zip(agents, methods, policies, strict=True):
        check_policy_method(agent, m, p)
    if len(set(methods)) != len(methods):
        raise ValueError(f"--policy: one policy per method (the files are named by the method), "
                         f"got the methods {methods}")
    check_files(methods)
    labels = list(label or [f"{m} ({p.parent.name.replace('seed', 'seed ')})"
                            if p.parent.name.startswith("seed") else m
                            for m, p in zip(methods, policies, strict=True)])
    model_arg = str(model) if model else None
    if paper:
        write_cases(agents[0], out, method=methods[0], label=labels[0], model=model_arg,
                    log=typer.echo)
        return
    result = write_preset_cases([CasePolicy(a, m, lab) for a, m, lab in
                                 zip(agents, methods, labels, strict=True)],
                                preset, out, model=model_arg, log=typer.echo)
    typer.echo(f"wrote {out / 'cases.json'} (scenes {result['seeds']})")
