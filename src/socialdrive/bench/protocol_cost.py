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

One run is one process on one core (`torch.set_num_threads(1)`): a 2-core machine runs two at a
time (`reproduce --jobs 2`); the wall clock on N machines is the longest-first schedule of the
runs on 2N slots, then the highway-env check's evaluations the same way.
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
from socialdrive.studies.learners.reproduce import HIGHWAY_CHECK_ENVS
from socialdrive.studies.learners.table import highway_picks

TRAIN_EPISODES = 5000
EVAL_EPISODES = 5000
EVAL_NUM_ENVS = 100  # `reproduce`'s eval_num_envs
TRAIN_NUM_ENVS = 8  # `reproduce`'s num_envs


#: the pre-registered protocols (docs/studies/preregistered.md), as `reproduce` runs them
PREREGISTERED_PROTOCOLS: tuple[Protocol, ...] = tuple(PROTOCOLS.values())


@dataclass(frozen=True)
class Run:
    preset: str
    method: str  # the method trained (SB3's check: `sb3_check.METHOD`)
    seed: int
    label: str  # the row it is reported under (the method, or the group's label)


def protocol_runs(protocols: tuple[Protocol, ...] = PREREGISTERED_PROTOCOLS) -> list[Run]:
    """Every training run of the protocols, in `reproduce`'s job order."""
    return [Run(p.preset, method, seed, method) for p in protocols
            for method, seed in seed_major(p.seeds)]


def highway_checks(protocols: tuple[Protocol, ...] = PREREGISTERED_PROTOCOLS) -> list[Run]:
    """The highway-env check's evaluations (best and worst seed of each method of a protocol;
    SB3's check row is not re-evaluated)."""
    out = []
    for p in protocols:
        per_run = {m: {k: {"success_rate": float(k)} for k in range(p.seeds[m])}
                   for m in p.methods}
        out += [Run(p.preset, m, k, m) for m, k in highway_picks(per_run)]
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
                  progress: bool = True) -> dict[str, Any]:
    for name, v in (("short_episodes", short_episodes), ("eval_episodes", eval_episodes),
                    ("highway_episodes", highway_episodes), ("cores_per_machine",
                                                             cores_per_machine)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if not machines or any(isinstance(n, bool) or not isinstance(n, int) or n < 1
                           for n in machines):
        raise ValueError(f"machines must be positive integers, got {machines!r}")
    committed = committed_training(runs_dir)
    runs, checks = protocol_runs(groups), highway_checks(groups)
    presets = sorted({r.preset for r in runs} | {"paper"})
    classes = sorted({_class(r.method) for r in runs})
    measure(classes[0], "paper", 2, 2, 1)  # imports and first calls, untimed
    bar = Progress(len(classes) * len(presets), "bench protocol", unit="short run",
                   enabled=progress)
    short = {}
    for c, p in itertools.product(classes, presets):
        short[(c, p)] = measure(c, p, short_episodes, eval_episodes, highway_episodes)
        bar.update(1, last=f"{c} on {p}")
    bar.close()
    per_run = []
    for r in runs:
        base = committed.get(r.method) or committed[_class(r.method)]
        train_s, scale = training_estimate(base, short[(_class(r.method), r.preset)],
                                           short[(_class(r.method), "paper")])
        eval_s = short[(_class(r.method), r.preset)]["eval_s_per_episode"] * EVAL_EPISODES
        per_run.append({"run": r, "train_s": train_s, "eval_s": eval_s, "scale": scale})
    check_s = [short[(_class(r.method), r.preset)]["highway_s_per_episode"] * EVAL_EPISODES
               for r in checks]
    run_s = [p["train_s"] + p["eval_s"] for p in per_run]
    wall = {n: schedule(run_s, n * cores_per_machine) + schedule(check_s, n * cores_per_machine)
            for n in machines}
    return {"runs": per_run, "checks": len(checks), "check_s": check_s, "short": short,
            "committed": committed, "cpu_s_train": sum(p["train_s"] for p in per_run),
            "cpu_s_eval": sum(p["eval_s"] for p in per_run), "cpu_s_checks": sum(check_s),
            "wall_s": wall, "cores_per_machine": cores_per_machine,
            "short_settings": {"episodes": short_episodes, "eval_episodes": eval_episodes,
                               "highway_episodes": highway_episodes}}


def format_lines(r: dict[str, Any]) -> list[str]:
    runs = r["runs"]
    by_preset: dict[str, int] = {}
    for p in runs:
        by_preset[p["run"].preset] = by_preset.get(p["run"].preset, 0) + 1
    lines = [f"protocol: {len(runs)} training runs ("
             + ", ".join(f"{k} {v}" for k, v in by_preset.items())
             + f"), {r['checks']} highway-env check evaluations; {TRAIN_EPISODES} training and "
               f"{EVAL_EPISODES} evaluation episodes per run"]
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
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for p in runs:
        rows.setdefault((p["run"].preset, p["run"].label), []).append(p)
    lines.append("per run (estimated): preset, method, runs, train_s (scale), eval_s")
    for (preset, label), ps in rows.items():
        lines.append(f"  {preset} {label}: runs={len(ps)} train_s={ps[0]['train_s']:.0f} "
                     f"(x{ps[0]['scale']:.2f} the paper preset's) eval_s={ps[0]['eval_s']:.0f}")
    total = r["cpu_s_train"] + r["cpu_s_eval"] + r["cpu_s_checks"]
    lines.append(f"cpu_hours: training {r['cpu_s_train'] / 3600:.1f}, evaluation "
                 f"{r['cpu_s_eval'] / 3600:.1f}, highway-env check {r['cpu_s_checks'] / 3600:.1f}, "
                 f"total {total / 3600:.1f}")
    for n, w in r["wall_s"].items():
        lines.append(f"wall_clock machines={n} (x{r['cores_per_machine']} cores, "
                     f"{r['cores_per_machine']} runs at a time each): {w / 3600:.1f} h")
    return lines
