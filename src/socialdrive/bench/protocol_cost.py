"""`socialdrive bench protocol`: what the pre-registered protocol costs (docs/runs.md, "What a protocol costs
cost").

The runs are counted from the protocols `reproduce --protocol` runs
(`studies.learners.protocols.PROTOCOLS`, in `seed_major` job order) and the highway-env check's
evaluations by `table.highway_picks`. The time of a run comes from measurements:

* training, 5000 episodes: the committed run logs (`results/runs/*/seed*/run.json`, the paper
  preset, 5000 episodes, 8 envs; the median over a method's seeds), scaled to a preset by the
  CPU time of short training runs measured here on that preset and on `paper` (same method
  class, same settings; `training_estimate`);
* evaluation, 5000 episodes on the batch backend (100 envs) and the highway-env check (5000
  episodes on 16 envs): a short evaluation measured here per preset, scaled up linearly.

One job is one process on one core (`torch.set_num_threads(1)`): a 2-core machine runs two at a
time (`reproduce --jobs 2`); the wall clock on N machines is the longest-first schedule of the
jobs on 2N slots, then the highway-env check's evaluations the same way.

With the batched trainer (`trainer="jax"`, `reproduce`'s default: the JAX update, up to
`group` seeds of a method per job), a DQN-family run's training time is the torch estimate
times the CPU time per seed of a short group of `group` seeds over that of the short torch
run (same method class, preset, episodes per seed); a job is a group, its time the sum of its
seeds'. The highway-env check's episodes are sized by power (`reproduce.check_episodes`) at a
planning success rate of `PLANNING_SUCCESS` (the learners' rates on `interactive`: 90-98 %).
"""

from __future__ import annotations

import itertools
import json
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from socialdrive.agents.methods import get_method, make_agent
from socialdrive.progress import Progress
from socialdrive.runs.evaluate import evaluate_policy
from socialdrive.runs.train import TrainSettings, train
from socialdrive.runs.trainers import trainer_of
from socialdrive.studies.learners.protocols import PROTOCOLS, Protocol, seed_major
from socialdrive.studies.learners.reproduce import (
    DEFAULT_GROUP,
    HIGHWAY_CHECK_ENVS,
    ReproduceSettings,
    check_episodes,
    job_groups,
)
from socialdrive.studies.learners.table import highway_picks

TRAIN_EPISODES = 5000
EVAL_EPISODES = 5000
EVAL_NUM_ENVS = 100  # `reproduce`'s eval_num_envs
TRAIN_NUM_ENVS = 8  # `reproduce`'s num_envs


#: the trainers a protocol's DQN family may train with (`reproduce --update`)
TRAINERS = ("torch", "jax")
#: the success (and 1 - collision) rate the highway-env check is planned for
PLANNING_SUCCESS = 0.95


#: the pre-registered protocols (docs/studies/preregistered.md), as `reproduce` runs them
PREREGISTERED_PROTOCOLS: tuple[Protocol, ...] = tuple(PROTOCOLS.values())


@dataclass(frozen=True)
class Run:
    preset: str
    method: str  # the method trained (SB3's check: `sb3_check.METHOD`)
    seed: int
    label: str  # the row it is reported under (the method, or the group's label)
    protocol: str = ""  # the protocol it belongs to


def protocol_runs(protocols: tuple[Protocol, ...] = PREREGISTERED_PROTOCOLS) -> list[Run]:
    """Every training run of the protocols, in `reproduce`'s job order."""
    return [Run(p.preset, method, seed, method, p.name) for p in protocols
            for method, seed in seed_major(p.seeds)]


def highway_checks(protocols: tuple[Protocol, ...] = PREREGISTERED_PROTOCOLS) -> list[Run]:
    """The highway-env check's evaluations (best and worst seed of each method of a protocol;
    SB3's check row is not re-evaluated)."""
    out = []
    for p in protocols:
        per_run = {m: {k: {"success_rate": float(k)} for k in range(p.seeds[m])}
                   for m in p.methods}
        out += [Run(p.preset, m, k, m, p.name) for m, k in highway_picks(per_run)]
    return out


def committed_training(runs_dir: Path) -> dict[str, dict[str, Any]]:
    """Per method: the median training wall time, updates/s and env steps/s of the committed
    5000-episode runs (their run.json), and the revisions they ran at."""
    found: dict[str, list[dict[str, Any]]] = {}
    for p in sorted(Path(runs_dir).glob("*/seed*/run.json")):
        m = json.loads(p.read_text())
        if m.get("status", "done") != "done" or int(m.get("episodes", 0)) != TRAIN_EPISODES:
            continue
        found.setdefault(m["method"], []).append(m)
    if not found:
        raise ValueError(f"{runs_dir}: no finished {TRAIN_EPISODES}-episode run logs "
                         f"(<method>/seed<k>/run.json)")
    out = {}
    for method, ms in found.items():
        row: dict[str, Any] = {"runs": len(ms), "wall_s": statistics.median(m["wall_s"] for m in ms),
                               "revisions": sorted({str(m.get("revision")) for m in ms})}
        if all(m.get("agent_s") and m.get("updates") for m in ms):
            row["updates_per_s"] = statistics.median(m["updates"] / m["agent_s"] for m in ms)
            row["agent_s"] = statistics.median(m["agent_s"] for m in ms)
            row["env_s"] = statistics.median(m["env_s"] for m in ms)
            row["transitions"] = statistics.median(m["transitions"] for m in ms)
        out[method] = row
    return out


def _class(method: str) -> str:
    """The method whose short runs stand for `method` on another preset: the env side's cost
    is the observation's (P(yield) for DQN-YI; a check's: the method it checks), the agent
    side's the DQN's update."""
    observation = get_method(trainer_of(method).obs_method).observation
    return "DQN-YI" if observation.sees_intention else "DQN"


def measure_short(method: str, preset: str, episodes: int, eval_episodes: int,
                  highway_episodes: int, seed: int = 0) -> dict[str, float]:
    """A short training run (`episodes`, 8 envs, batch), a short evaluation (batch, 100 envs)
    and a short highway-env evaluation (16 envs) of `method` on `preset`, timed in CPU seconds
    of this process (on a shared machine, its wall time counts the other jobs too; the
    training's own env_s is wall time, used only as a ratio between presets)."""
    torch.set_num_threads(1)
    config = {"preset": preset}
    with tempfile.TemporaryDirectory() as tmp:
        s = TrainSettings(method, seed=seed, episodes=episodes, num_envs=TRAIN_NUM_ENVS,
                          checkpoint_every=10**6, env_config=config, tensorboard=False)
        t0 = time.process_time()
        timing = train(s, tmp, progress=False).timing
        train_s = time.process_time() - t0
    m = get_method(method)
    from socialdrive.runs.envs import make_method_env

    env = make_method_env(m, 1, "batch", config)
    shape, n = env.single_observation_space.shape, int(env.single_action_space.n)
    env.close()
    agent = make_agent(m, shape, n, seed=seed)
    t0 = time.process_time()
    evaluate_policy(agent, m, eval_episodes, EVAL_NUM_ENVS, "batch", config)
    eval_s = time.process_time() - t0
    t0 = time.process_time()
    evaluate_policy(agent, m, highway_episodes, HIGHWAY_CHECK_ENVS, "highway", config)
    highway_s = time.process_time() - t0
    return {"train_s": train_s, "train_episodes": episodes, "env_s": timing["env_s"],
            "transitions": timing["transitions"], "updates": timing["updates"],
            "eval_s_per_episode": eval_s / eval_episodes,
            "highway_s_per_episode": highway_s / highway_episodes}


def measure_group(method: str, preset: str, episodes: int, group: int) -> dict[str, float]:
    """A short training group of `group` seeds (`episodes` each, 8 envs a seed, batch, the JAX
    update) of `method` on `preset`: its CPU time per seed (this process's: XLA runs on its one
    thread, `agents.batched`)."""
    from socialdrive.runs.train import train_group

    torch.set_num_threads(1)
    config = {"preset": preset}
    with tempfile.TemporaryDirectory() as tmp:
        settings = [TrainSettings(method, seed=k, episodes=episodes, num_envs=TRAIN_NUM_ENVS,
                                  checkpoint_every=10**6, env_config=config, tensorboard=False,
                                  update="jax") for k in range(group)]
        t0 = time.process_time()
        train_group(settings, tmp, progress=False)
        cpu = time.process_time() - t0
    return {"train_s_per_seed": cpu / group, "group": group, "train_episodes": episodes}


def is_batched(method: str) -> bool:
    """Whether the batched trainer trains `method` (our loop's DQN family; not the checks)."""
    return not trainer_of(method).check and get_method(method).algo == "dqn"


def training_estimate(committed: dict[str, Any], short: dict[str, float],
                      short_paper: dict[str, float]) -> tuple[float, float]:
    """A 5000-episode run's training time on the short run's preset, and its ratio to the
    committed (paper-preset) one: the committed time scaled by the CPU time of the same short
    run (same method class, episodes, envs) on the preset over that on `paper`. Past its first
    200 transitions a short run does an update per transition, as the long one does, so the
    ratio carries both the preset's transitions per episode and its env cost per transition."""
    scale = short["train_s"] / short_paper["train_s"]
    return committed["wall_s"] * scale, scale


def schedule(durations: list[float], slots: int) -> float:
    """The makespan of the jobs, longest first, each on the slot that frees first."""
    free = [0.0] * slots
    for d in sorted(durations, reverse=True):
        i = int(np.argmin(free))
        free[i] += d
    return max(free) if durations else 0.0


def protocol_cost(runs_dir: Path, groups: tuple[Protocol, ...] = PREREGISTERED_PROTOCOLS,
                  short_episodes: int = 300, eval_episodes: int = 500,
                  highway_episodes: int = 32, machines: tuple[int, ...] = (1, 4, 16),
                  cores_per_machine: int = 2, measure=measure_short,
                  progress: bool = True, trainer: str = "jax", group: int = DEFAULT_GROUP,
                  measure_jax=measure_group) -> dict[str, Any]:
    """The protocols' cost with `trainer` ("torch": every run its own job, the highway-env
    check as long as the evaluation; "jax": the batched trainer and the power-sized check, as
    `reproduce` runs a new folder)."""
    if trainer not in TRAINERS:
        raise ValueError(f"--trainer {trainer!r}; allowed: {', '.join(TRAINERS)}")
    for name, v in (("short_episodes", short_episodes), ("eval_episodes", eval_episodes),
                    ("highway_episodes", highway_episodes), ("cores_per_machine",
                                                             cores_per_machine),
                    ("group", group)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if not machines or any(isinstance(n, bool) or not isinstance(n, int) or n < 1
                           for n in machines):
        raise ValueError(f"machines must be positive integers, got {machines!r}")
    committed = committed_training(runs_dir)
    runs, checks = protocol_runs(groups), highway_checks(groups)
    presets = sorted({r.preset for r in runs} | {"paper"})
    classes = sorted({_class(r.method) for r in runs})
    jax = trainer == "jax"
    measure(classes[0], "paper", 2, 2, 1)  # imports and first calls, untimed
    if jax:
        measure_jax(classes[0], "paper", 2, 1)  # (and the JAX compile)
    bar = Progress(len(classes) * len(presets) * (1 + jax), "bench protocol",
                   unit="short run", enabled=progress)
    short, short_jax = {}, {}
    for c, p in itertools.product(classes, presets):
        short[(c, p)] = measure(c, p, short_episodes, eval_episodes, highway_episodes)
        bar.update(1, last=f"{c} on {p}")
        if jax:
            short_jax[(c, p)] = measure_jax(c, p, short_episodes, group)
            bar.update(1, last=f"{c} on {p}, a JAX group of {group}")
    bar.close()
    per_run = []
    for r in runs:
        base = committed.get(r.method) or committed[_class(r.method)]
        key = (_class(r.method), r.preset)
        train_s, scale = training_estimate(base, short[key], short[(key[0], "paper")])
        speedup = 1.0
        own = next((p.update for p in groups if p.name == r.protocol), None)
        if jax and is_batched(r.method) and own != "torch":  # (a protocol of torch: as it is)
            speedup = short[key]["train_s"] / short_jax[key]["train_s_per_seed"]
        eval_s = short[key]["eval_s_per_episode"] * EVAL_EPISODES
        per_run.append({"run": r, "train_s": train_s / speedup, "eval_s": eval_s,
                        "scale": scale, "speedup": speedup})
    check_n = (check_episodes(ReproduceSettings(highway_sizing="power", update="torch"),
                              {"success_rate": PLANNING_SUCCESS,
                               "collision_rate": 1 - PLANNING_SUCCESS})
               if jax else EVAL_EPISODES)
    check_s = [short[(_class(r.method), r.preset)]["highway_s_per_episode"] * check_n
               for r in checks]
    sizes = {p.name: group if jax and p.update != "torch" else 1 for p in groups}
    jobs = protocol_jobs(per_run, sizes)
    wall = {n: schedule([j["s"] for j in jobs], n * cores_per_machine)
            + schedule(check_s, n * cores_per_machine) for n in machines}
    by_protocol = {}
    for p in groups:
        mine = [j for j in jobs if j["protocol"] == p.name]
        mine_checks = [s for r, s in zip(checks, check_s, strict=True) if r.protocol == p.name]
        by_protocol[p.name] = (schedule([j["s"] for j in mine], cores_per_machine)
                               + schedule(mine_checks, cores_per_machine))
    return {"runs": per_run, "checks": len(checks), "check_s": check_s, "short": short,
            "short_jax": short_jax, "trainer": trainer, "group": group if jax else 1,
            "check_episodes": check_n, "jobs": len(jobs),
            "committed": committed, "cpu_s_train": sum(p["train_s"] for p in per_run),
            "cpu_s_eval": sum(p["eval_s"] for p in per_run), "cpu_s_checks": sum(check_s),
            "wall_s": wall, "wall_s_by_protocol": by_protocol,
            "cores_per_machine": cores_per_machine,
            "short_settings": {"episodes": short_episodes, "eval_episodes": eval_episodes,
                               "highway_episodes": highway_episodes}}


def protocol_jobs(per_run: list[dict[str, Any]], group: int | dict[str, int]
                  ) -> list[dict[str, Any]]:
    """The jobs `reproduce` makes of the runs (`reproduce.job_groups`: up to `group` seeds of
    a method of our loop per job, per protocol; `group` one size, or one per protocol): each
    job's protocol, preset and time (its runs' training and evaluation, one after another in
    one process)."""
    jobs = []
    for name in dict.fromkeys(p["run"].protocol for p in per_run):
        mine = {(p["run"].method, p["run"].seed): p for p in per_run
                if p["run"].protocol == name}
        size = group if isinstance(group, int) else group.get(name, 1)
        for method, seeds in job_groups(list(mine), size):
            first = mine[method, seeds[0]]["run"]
            jobs.append({"protocol": name, "preset": first.preset, "method": method,
                         "seeds": seeds,
                         "s": sum(mine[method, k]["train_s"] + mine[method, k]["eval_s"]
                                  for k in seeds)})
    return jobs


def format_lines(r: dict[str, Any]) -> list[str]:
    runs = r["runs"]
    by_preset: dict[str, int] = {}
    for p in runs:
        by_preset[p["run"].preset] = by_preset.get(p["run"].preset, 0) + 1
    lines = [f"protocol: {len(runs)} training runs ("
             + ", ".join(f"{k} {v}" for k, v in by_preset.items())
             + f"), {r['checks']} highway-env check evaluations of {r['check_episodes']} "
               f"episodes; {TRAIN_EPISODES} training and {EVAL_EPISODES} evaluation episodes "
               f"per run"]
    if r["trainer"] == "jax":
        lines.append(f"trainer: jax (the batched trainer: the DQN family's seeds {r['group']} "
                     f"per job, {r['jobs']} jobs); the highway-env check sized by power at "
                     f"{PLANNING_SUCCESS:.0%} success")
    else:
        lines.append(f"trainer: torch (one run per job, {r['jobs']} jobs); the highway-env "
                     f"check as long as the evaluation")
    lines.append("committed 5000-episode runs (paper preset, median over seeds):")
    for method, c in r["committed"].items():
        extra = (f" updates_per_s={c['updates_per_s']:.0f} agent_s={c['agent_s']:.0f} "
                 f"env_s={c['env_s']:.0f}" if "updates_per_s" in c else "")
        lines.append(f"  {method}: train_s={c['wall_s']:.0f} ({c['runs']} runs){extra}")
    lines.append("short runs measured here (train: {episodes} episodes, 8 envs; eval: "
                 "{eval_episodes} batch episodes, {highway_episodes} highway-env episodes):"
                 .format(**r["short_settings"]))
    for (c, preset), s in sorted(r["short"].items()):
        lines.append(f"  {c} on {preset}: train_s={s['train_s']:.1f} env_s={s['env_s']:.1f} "
                     f"(transitions {s['transitions']}, updates {s['updates']}) "
                     f"eval_s_per_episode={s['eval_s_per_episode']:.4f} "
                     f"highway_s_per_episode={s['highway_s_per_episode']:.3f}")
    for (c, preset), g in sorted(r["short_jax"].items()):
        lines.append(f"  {c} on {preset}, a JAX group of {g['group']}: "
                     f"train_s_per_seed={g['train_s_per_seed']:.1f} (x"
                     f"{r['short'][(c, preset)]['train_s'] / g['train_s_per_seed']:.2f} less "
                     f"than torch's)")
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for p in runs:
        rows.setdefault((p["run"].preset, p["run"].label), []).append(p)
    lines.append("per run (estimated): preset, method, runs, train_s (scale, speedup), eval_s")
    for (preset, label), ps in rows.items():
        batched = (f", /{ps[0]['speedup']:.2f} batched" if ps[0]["speedup"] != 1.0 else "")
        lines.append(f"  {preset} {label}: runs={len(ps)} train_s={ps[0]['train_s']:.0f} "
                     f"(x{ps[0]['scale']:.2f} the paper preset's{batched}) "
                     f"eval_s={ps[0]['eval_s']:.0f}")
    total = r["cpu_s_train"] + r["cpu_s_eval"] + r["cpu_s_checks"]
    lines.append(f"cpu_hours: training {r['cpu_s_train'] / 3600:.1f}, evaluation "
                 f"{r['cpu_s_eval'] / 3600:.1f}, highway-env check {r['cpu_s_checks'] / 3600:.1f}, "
                 f"total {total / 3600:.1f}")
    for n, w in r["wall_s"].items():
        lines.append(f"wall_clock machines={n} (x{r['cores_per_machine']} cores, "
                     f"{r['cores_per_machine']} jobs at a time each): {w / 3600:.1f} h")
    for name, w in r["wall_s_by_protocol"].items():
        lines.append(f"wall_clock protocol={name} machines=1: {w / 3600:.2f} h")
    return lines
