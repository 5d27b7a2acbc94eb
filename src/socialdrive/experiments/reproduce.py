"""`socialdrive reproduce`: train and evaluate every method over seeds; write Table II, the
reward curves and the case studies. Resumable: finished runs and evaluations are reused.

Outputs in `out/`: `table2.csv`, `table2.md`, `reward_curves.png`, `case1.png`, `case2.png`,
`case1.gif`, `case2.gif`, `protocol.json` (settings, revision, wall times), and `runs/` with one
folder per (method, seed) (episode logs, evaluations, policies, checkpoints).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import ABLATIONS, PAPER_METHODS, get_method, load_agent
from socialdrive.atomic import atomic_write_text
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.experiments.case_studies import write_cases
from socialdrive.experiments.curves import plot_reward_curves
from socialdrive.experiments.executors import check_executor, run_jobs
from socialdrive.experiments.run_files import ResultsFiles, RunFiles
from socialdrive.experiments.runs import EvalSettings, evaluate_run, run_job
from socialdrive.experiments.sb3_check import METHOD as SB3_METHOD
from socialdrive.experiments.sb3_check import sb3_job
from socialdrive.experiments.table2 import (
    HIGHWAY,
    highway_picks,
    run_evaluation,
    training_wall_s,
    write_tables,
)
from socialdrive.experiments.train import TrainSettings
from socialdrive.provenance import command_line, git_revision


@dataclass
class ReproduceSettings:
    out: Path = Path("results")
    methods: tuple[str, ...] = tuple(m.name for m in PAPER_METHODS)
    seeds: int = 5
    train_episodes: int = 5000
    eval_episodes: int = 5000
    backend: str = "batch"
    num_envs: int = 8
    eval_num_envs: int = 100
    jobs: int = 2
    checkpoint_every: int = 250
    highway_check: bool = True  # re-evaluate the best and worst seed on highway-env
    cases: bool = True
    sb3: bool = True  # the Stable-Baselines3 DQN check row
    ablations: bool = False  # DQN-history, DQN-oracle, DQN-YI-ngsim -> ablations.md
    hp: Hyperparams = TABLE_I
    model: str | None = None
    env_config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in self.methods:
            get_method(name)
        check_bounds(self, {name: POSITIVE_INTEGER for name in (
            "seeds", "train_episodes", "eval_episodes", "num_envs", "eval_num_envs", "jobs",
            "checkpoint_every")})
        self.out = Path(self.out)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out"], d["hp"], d["methods"] = str(self.out), self.hp.to_dict(), list(self.methods)
        return d


HIGHWAY_CHECK_ENVS = 16  # highway-env steps its envs one by one: more envs buy nothing

#: `--quick`: small budgets, the README's main job (minutes on 2 cores)
QUICK = {"seeds": 1, "train_episodes": 150, "eval_episodes": 100, "checkpoint_every": 50}


def reproduce(settings: ReproduceSettings, log=print, executor: str = "process",
              address: str | None = None) -> dict[str, Any]:
    """The protocol. `executor`, `address`: how its jobs run (`executors.run_jobs`: processes
    on this machine, or Ray tasks on the Ray at `address`, a local one when None); not a
    setting of the results, which are the same either way."""
    check_executor(executor, address)
    t0 = time.perf_counter()
    results = ResultsFiles(settings.out)
    # a Ray worker's working directory need not be this one (on a cluster: another machine)
    runs_dir = results.runs.resolve() if executor == "ray" else results.runs
    run = partial(run_jobs, executor=executor, address=address)
    jobs: list = []
    methods = settings.methods + (
        tuple(m.name for m in ABLATIONS if m.name not in settings.methods)
        if settings.ablations else ())
    for name, seed in run_list(methods, settings.seeds, settings.sb3):
        if name == SB3_METHOD:
            jobs.append(partial(sb3_job, str(runs_dir), seed, settings.train_episodes,
                                _eval_settings(settings), settings.hp,
                                dict(settings.env_config), settings.num_envs))
        else:
            jobs.append(partial(run_job, _train_settings(settings, name, seed), str(runs_dir),
                                _eval_settings(settings),
                                settings.jobs == 1 and executor == "process"))
    log(f"{len(jobs)} runs ({len(methods) + settings.sb3} methods x {settings.seeds} seeds), "
        f"{settings.jobs} at a time; {settings.train_episodes} training and "
        f"{settings.eval_episodes} evaluation episodes each, backend {settings.backend}"
        + (f"; as Ray tasks ({address or f'a local Ray of {settings.jobs} CPUs'})"
           if executor == "ray" else ""))

    def done(r: dict[str, Any]) -> None:
        e = r["eval"]["summary"]
        log(f"  {r['method']} seed {r['seed']}: collision {e['collision_rate']:.1%}, success "
            f"{e['success_rate']:.1%}, avg reward {e['avg_reward']:.2f}")

    run(jobs, settings.jobs, on_done=done)
    t_runs = time.perf_counter() - t0
    runs = {m: list(range(settings.seeds))
            for m in methods + ((SB3_METHOD,) if settings.sb3 else ())}
    if settings.highway_check and settings.backend != HIGHWAY:
        _highway_check(settings, runs_dir, log, run)
    train_sum = training_wall_s(runs_dir, {m: runs[m] for m in methods})
    header = (f"command: `{command_line()}`  \nrevision: "
              f"`{git_revision()}`  \nwall time of this command: "
              f"{time.perf_counter() - t0:.0f} s (finished runs and evaluations are reused); "
              f"training wall time summed over the runs (all sessions): {train_sum / 60:.0f} min "
              f"({settings.jobs} at a time)")
    ablations = [m for m in methods if m not in settings.methods]
    for note in write_tables(settings.out, runs, ablations, "Table II, reproduced", header,
                             settings.backend, settings.highway_check):
        log("  " + note)
    curves = {m: [_returns(RunFiles(runs_dir, m, seed)) for seed in range(settings.seeds)]
              for m in settings.methods}
    plot_reward_curves(curves, results.reward_curves,
                       window=max(1, min(100, settings.train_episodes // 10)))
    cases = (_cases(settings, runs_dir, log)
             if settings.cases and "DQN-YI" in settings.methods else {})
    protocol = {"settings": settings.to_dict(), "revision": git_revision(),
                "command": command_line(),
                "wall_s_runs": round(t_runs, 1),
                "wall_s_training_all_runs": round(train_sum, 1),
                "wall_s_total": round(time.perf_counter() - t0, 1), "cases": cases}
    atomic_write_text(results.protocol, json.dumps(protocol, indent=2) + "\n")
    log(f"wrote {results.table2_csv}, {results.table2_md}, {results.reward_curves}")
    return protocol


def run_list(methods: tuple[str, ...], seeds: int, sb3: bool) -> list[tuple[str, int]]:
    """The (method, seed) of a protocol's training runs, in job order: each method's seeds
    0..seeds-1, then the SB3 check's (`sb3_check.METHOD`) if `sb3`. `reproduce` makes its jobs
    from it, `protocol_cost` counts them."""
    return ([(m, k) for m in methods for k in range(seeds)]
            + ([(SB3_METHOD, k) for k in range(seeds)] if sb3 else []))


def _train_settings(settings: ReproduceSettings, method: str, seed: int) -> TrainSettings:
    return TrainSettings(method, seed=seed, episodes=settings.train_episodes,
                         num_envs=settings.num_envs, backend=settings.backend,
                         checkpoint_every=settings.checkpoint_every,
                         env_config=dict(settings.env_config), hp=settings.hp,
                         model=settings.model)


def _eval_settings(settings: ReproduceSettings) -> EvalSettings:
    return EvalSettings(settings.eval_episodes, settings.eval_num_envs, settings.backend,
                        env_config=dict(settings.env_config))


def _returns(files: RunFiles) -> np.ndarray:
    return np.array([float(r["return"]) for r in files.read_episodes()])


def _highway_check(settings: ReproduceSettings, runs_dir: Path, log, run=run_jobs) -> None:
    """Best and worst seed (by success rate) of each method, evaluated again on highway-env
    (jobs of `run`, `executors.run_jobs` by default: `settings.jobs` processes at a time; each
    evaluation is cached beside its run); `table2.write_tables` notes them."""
    ev = EvalSettings(settings.eval_episodes, HIGHWAY_CHECK_ENVS, HIGHWAY,
                      env_config=dict(settings.env_config))
    per_run = {m: {k: run_evaluation(runs_dir, m, k, settings.backend)["summary"]
                   for k in range(settings.seeds)} for m in settings.methods}
    picks = highway_picks(per_run)
    log(f"highway-env check: {len(picks)} evaluations of {settings.eval_episodes} episodes")
    run([partial(_evaluate_job, str(runs_dir), method, seed, ev, settings.model)
         for method, seed in picks], settings.jobs)


def _evaluate_job(runs_dir: str, method: str, seed: int, ev: EvalSettings,
                  model: str | None) -> dict[str, Any]:
    r = evaluate_run(RunFiles(runs_dir, method, seed), method, ev, model)
    return {"method": method, "seed": seed, "summary": r["summary"]}


def _cases(settings: ReproduceSettings, runs_dir: Path, log) -> dict[str, Any]:
    agent = load_agent(RunFiles(runs_dir, "DQN-YI", 0).policy)
    return write_cases(agent, settings.out, "DQN-YI", "DQN-YI (seed 0)", model=settings.model,
                       seed=0, log=log)
