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
from socialdrive.experiments.case_studies import write_cases
from socialdrive.experiments.comparisons import render_by_intention, render_differences
from socialdrive.experiments.curves import plot_reward_curves
from socialdrive.experiments.run_files import RunFiles
from socialdrive.experiments.runs import EvalSettings, evaluate_run, run_job, run_jobs
from socialdrive.experiments.sb3_check import METHOD as SB3_METHOD
from socialdrive.experiments.sb3_check import sb3_job
from socialdrive.experiments.table2 import render_markdown, table_rows, write_csv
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
        for name in ("seeds", "train_episodes", "eval_episodes", "num_envs", "eval_num_envs",
                     "jobs", "checkpoint_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        self.out = Path(self.out)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out"], d["hp"], d["methods"] = str(self.out), self.hp.to_dict(), list(self.methods)
        return d


HIGHWAY_CHECK_ENVS = 16  # highway-env steps its envs one by one: more envs buy nothing

#: `--quick`: small budgets, the README's main job (minutes on 2 cores)
QUICK = {"seeds": 1, "train_episodes": 150, "eval_episodes": 100, "checkpoint_every": 50}


def reproduce(s: ReproduceSettings, log=print) -> dict[str, Any]:
    t0 = time.perf_counter()
    runs_dir = s.out / "runs"
    jobs: list = []
    methods = s.methods + (tuple(m.name for m in ABLATIONS if m.name not in s.methods)
                           if s.ablations else ())
    for name in methods:
        for seed in range(s.seeds):
            jobs.append(partial(run_job, _train_settings(s, name, seed), str(runs_dir),
                                _eval_settings(s), s.jobs == 1))
    if s.sb3:
        for seed in range(s.seeds):
            jobs.append(partial(sb3_job, str(runs_dir), seed, s.train_episodes,
                                _eval_settings(s), s.hp, dict(s.env_config), s.num_envs))
    log(f"{len(jobs)} runs ({len(methods) + s.sb3} methods x {s.seeds} seeds), {s.jobs} at a time; "
        f"{s.train_episodes} training and {s.eval_episodes} evaluation episodes each, "
        f"backend {s.backend}")

    def done(r: dict[str, Any]) -> None:
        e = r["eval"]["summary"]
        log(f"  {r['method']} seed {r['seed']}: collision {e['collision_rate']:.1%}, success "
            f"{e['success_rate']:.1%}, avg reward {e['avg_reward']:.2f}")

    results = run_jobs(jobs, s.jobs, on_done=done)
    t_runs = time.perf_counter() - t0
    per_run: dict[str, dict[int, dict[str, float]]] = {
        m: {} for m in methods + ((SB3_METHOD,) if s.sb3 else ())}
    per_intent: dict[str, dict[int, dict[str, Any]]] = {}
    retrains = sorted((r["retrain"] for r in results if r.get("retrain")),
                      key=lambda c: (c["method"], c["seed"]))
    for r in results:
        per_run[r["method"]][r["seed"]] = r["eval"]["summary"]
        if r["eval"].get("by_intention"):
            per_intent.setdefault(r["method"], {})[r["seed"]] = r["eval"]["by_intention"]
    ablation_names = {m.name for m in ABLATIONS} - set(s.methods)
    rows = table_rows({m: v for m, v in per_run.items() if m not in ablation_names})
    notes = [f"{s.train_episodes} training episodes per run, {s.eval_episodes} greedy evaluation "
             f"episodes per run on the {s.backend} backend, evaluation seeds disjoint from "
             f"training seeds (docs/DESIGN.md, 'Evaluation').",
             "Average reward is the episode return of eq. (20) unnormalised (up to 3 per policy "
             "step, docs/DESIGN.md 'Reward'); the paper's 6.7-10.6 imply a scaling or episode "
             "length it does not state, so compare rewards within our columns only."]
    if s.sb3:
        notes.append(f"{SB3_METHOD}: Stable-Baselines3's DQN with Table I's hyperparameters on "
                     f"the same {s.num_envs} envs of the {s.backend} backend (a check on our DQN; "
                     f"its loss is Huber, ours the paper's squared error).")
    if s.highway_check and s.backend != "highway":
        notes += _highway_check(s, {m: per_run[m] for m in s.methods}, runs_dir, log)
    train_sum = sum(_train_wall(runs_dir, m, k) for m in methods for k in range(s.seeds))
    header = (f"# Table II, reproduced\n\ncommand: `{command_line()}`  \nrevision: "
              f"`{git_revision()}`  \nwall time of this command: "
              f"{time.perf_counter() - t0:.0f} s (finished runs and evaluations are reused); "
              f"training wall time summed over the runs (all sessions): {train_sum / 60:.0f} min "
              f"({s.jobs} at a time)")
    write_csv(s.out / "table2.csv", rows)
    if s.ablations:
        keep = [m for m in ("DQN", "DQN-YI") if m in per_run] + sorted(ablation_names)
        ab_rows = table_rows({m: per_run[m] for m in keep})
        write_csv(s.out / "ablations.csv", ab_rows)
        atomic_write_text(s.out / "ablations.md", render_markdown(
            ab_rows, header.replace("# Table II, reproduced", "# Ablations"), sections=[
                render_differences({m: per_run[m] for m in keep}),
                render_by_intention({m: per_intent[m] for m in keep if m in per_intent})],
            notes=notes + [
                "DQN-history: the last 4 policy steps (2 s) of Kinematics observations; "
                "DQN-oracle: the TV's true intention appended; DQN-YI-ngsim: P(yield) from "
                "the NGSIM-fit model instead of the simulator-fit one."]))
    if retrains:
        notes.append(_retrain_summary(retrains))
    table_methods = [m for m in per_run if m not in ablation_names]
    atomic_write_text(s.out / "table2.md", render_markdown(rows, header, notes, sections=[
        render_differences({m: per_run[m] for m in table_methods}),
        render_by_intention({m: per_intent[m] for m in table_methods if m in per_intent})]))
    curves = {m: [_returns(RunFiles(runs_dir, m, seed)) for seed in range(s.seeds)]
              for m in s.methods}
    plot_reward_curves(curves, s.out / "reward_curves.png",
                       window=max(1, min(100, s.train_episodes // 10)))
    cases = _cases(s, runs_dir, log) if s.cases and "DQN-YI" in s.methods else {}
    protocol = {"settings": s.to_dict(), "revision": git_revision(), "command": command_line(),
                "wall_s_runs": round(t_runs, 1),
                "wall_s_training_all_runs": round(train_sum, 1),
                "wall_s_total": round(time.perf_counter() - t0, 1), "cases": cases}
    atomic_write_text(s.out / "protocol.json", json.dumps(protocol, indent=2) + "\n")
    log(f"wrote {s.out / 'table2.csv'}, {s.out / 'table2.md'}, {s.out / 'reward_curves.png'}")
    return protocol


def _train_settings(s: ReproduceSettings, method: str, seed: int) -> TrainSettings:
    return TrainSettings(method, seed=seed, episodes=s.train_episodes, num_envs=s.num_envs,
                         backend=s.backend, checkpoint_every=s.checkpoint_every,
                         env_config=dict(s.env_config), hp=s.hp, model=s.model)


def _eval_settings(s: ReproduceSettings) -> EvalSettings:
    return EvalSettings(s.eval_episodes, s.eval_num_envs, s.backend,
                        env_config=dict(s.env_config))


def _retrain_summary(checks: list[dict[str, Any]]) -> str:
    """One note on the runs trained again because their policy file was not kept: the table
    holds the new evaluations; the old ones show how far a retrain moves a result."""
    same = sum(c["identical"] for c in checks)
    parts = [f"{c['method']} {c['seed']}: {100 * c['before']['collision_rate']:.1f} -> "
             f"{100 * c['after']['collision_rate']:.1f}" for c in checks]
    return (f"{len(checks)} runs were trained again from their seed because their policy files "
            f"had not been kept (a new machine); {same} came out identical. The table holds the "
            f"new evaluations (of the committed policies); the old ones are kept as "
            f"`eval_batch.before-retrain.json`. Collision % before -> after: "
            + "; ".join(parts) + ".")


def _train_wall(runs_dir: Path, method: str, seed: int) -> float:
    """Training wall time of a run over all its sessions (resumes included), from run.json."""
    return float(RunFiles(runs_dir, method, seed).read_manifest().get("wall_s", 0.0))


def _returns(files: RunFiles) -> np.ndarray:
    return np.array([float(r["return"]) for r in files.read_episodes()])


def _highway_check(s: ReproduceSettings, per_run, runs_dir: Path, log) -> list[str]:
    """Best and worst seed (by success rate) of each method, evaluated again on highway-env
    (in parallel processes, `s.jobs` at a time; each evaluation is cached beside its run)."""
    ev = EvalSettings(s.eval_episodes, HIGHWAY_CHECK_ENVS, "highway",
                      env_config=dict(s.env_config))
    picks = []
    for method, seeds in per_run.items():
        ranked = sorted(seeds, key=lambda k: seeds[k]["success_rate"])
        picks += [(method, seed) for seed in sorted({ranked[0], ranked[-1]})]
    log(f"highway-env check: {len(picks)} evaluations of {s.eval_episodes} episodes")
    jobs = [partial(_evaluate_job, str(runs_dir), method, seed, ev, s.model)
            for method, seed in picks]
    checked = {(r["method"], r["seed"]): r["summary"] for r in run_jobs(jobs, s.jobs)}
    notes = []
    for method, seed in picks:
        r, b = checked[(method, seed)], per_run[method][seed]
        agree = all(_overlap(b, r, m) for m in ("collision_rate", "success_rate"))
        notes.append(f"highway-env check, {method} seed {seed}: collision "
                     f"{r['collision_rate']:.2%} vs {b['collision_rate']:.2%} ({s.backend}), "
                     f"success {r['success_rate']:.2%} vs {b['success_rate']:.2%}: "
                     f"{'intervals overlap' if agree else 'INTERVALS DO NOT OVERLAP'}")
        log("  " + notes[-1])
    return notes


def _evaluate_job(runs_dir: str, method: str, seed: int, ev: EvalSettings,
                  model: str | None) -> dict[str, Any]:
    r = evaluate_run(RunFiles(runs_dir, method, seed), method, ev, model)
    return {"method": method, "seed": seed, "summary": r["summary"]}


def _overlap(a: dict[str, float], b: dict[str, float], m: str) -> bool:
    return a[f"{m}_lo"] <= b[f"{m}_hi"] and b[f"{m}_lo"] <= a[f"{m}_hi"]


def _cases(s: ReproduceSettings, runs_dir: Path, log) -> dict[str, Any]:
    agent = load_agent(RunFiles(runs_dir, "DQN-YI", 0).policy)
    return write_cases(agent, s.out, "DQN-YI", "DQN-YI (seed 0)", model=s.model, seed=0, log=log)
