"""Train one (method, seed): a readable single-purpose loop over a vector environment.

Each vector step gives `num_envs` transitions; the agent learns from them (the DQNs keep one
gradient update per transition, as with one environment; A2C one update per rollout). The
run writes, under `<out>/<method>/seed<k>/`: `episodes.csv` (one row per training episode),
`checkpoint.pt` every `checkpoint_every` episodes (atomic), `policy.pt` at the end,
TensorBoard scalars in `tb/`, and `run.json` (settings, revision, status, timings).

Resuming (`resume=True`) restores the checkpoint (networks, optimiser, replay memory, random
states, counters) and the episode log up to it, and starts fresh episodes from a seed derived
from (seed, episodes done): a killed run loses at most one checkpoint interval.

One writer per run folder: `train` holds the folder's OS lock (`RunFiles.lock`) for the run's
life; a second writer gets a ValueError naming the folder.

Ctrl-C (SIGINT) stops a run cleanly: the loop ends at the next vector step, the log and a
checkpoint of the episodes finished so far are written, `run.json` says "stopped", and
`Interrupted` (a KeyboardInterrupt) is raised; `--resume` continues from there. The run's life
around the loop (the stop flag, the resume rules, the retrain of a finished run whose policy
file is gone) is `lifecycle.py`'s; `train` returns a `TrainResult`.
"""

from __future__ import annotations

import dataclasses
import shutil
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import get_method, make_agent
from socialdrive.agents.persistence import load_payload, require
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, integer
from socialdrive.progress import Progress
from socialdrive.provenance import command_line, git_revision, machine
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.lifecycle import (
    Interrupted,
    finished_before,
    refuse_overwrite,
    refuse_resume_without_run,
    sigint_stops_training,
    stop_requested,
)
from socialdrive.runs.run import Run
from socialdrive.sim.episode_stats import RecordEpisodes

MAX_SEED = 899  # training env seeds stay below 1e9; evaluation seeds start at 2e9 (disjoint)
TRAIN_SEED_STRIDE = 1_000_003
__all__ = ["Interrupted", "TrainResult", "TrainSettings", "stop_requested", "train",
           "train_env_seed"]


def train_env_seed(seed: int, episodes_done: int) -> int:
    """The env seed a run of training seed `seed` resets with after `episodes_done` episodes."""
    return seed * TRAIN_SEED_STRIDE + episodes_done


#: TrainSettings' declared bounds (`socialdrive.bounds`)
TRAIN_BOUNDS = {"seed": integer(0, MAX_SEED), "episodes": POSITIVE_INTEGER,
                "num_envs": POSITIVE_INTEGER, "checkpoint_every": POSITIVE_INTEGER}


@dataclass
class TrainSettings:
    method: str
    seed: int = 0
    episodes: int = 5000
    num_envs: int = 1
    backend: str = "batch"
    checkpoint_every: int = 250  # episodes
    env_config: dict[str, Any] = field(default_factory=dict)
    hp: Hyperparams = TABLE_I
    model: str | None = None  # intention model file (DQN-YI); None: the packaged default
    tensorboard: bool = True

    def __post_init__(self) -> None:
        get_method(self.method)
        check_bounds(self, TRAIN_BOUNDS)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["hp"] = self.hp.to_dict()
        return d


@dataclass(frozen=True)
class TrainResult:
    """What a `train` call did: the run's files, `status` ("trained": this call trained it, to
    the end or to `max_transitions`; "done before": it was finished, nothing to do) and the
    timings of the session (`run.TIMING_KEYS`: this call's, or the finished run's)."""

    files: RunFiles
    status: str
    timing: dict[str, Any]


def train(settings: TrainSettings, out: str | Path, resume: bool = False, progress: bool = True,
          max_transitions: int | None = None, require_run: bool = False) -> TrainResult:
    """Train `settings.method` for `settings.episodes` episodes (`TrainResult`).

    `max_transitions` stops early (benchmarks, tests): the run is then left resumable.
    `require_run` (with `resume`; the CLI's `--resume`): the folder must hold a run to continue.
    Holds the run folder's lock throughout; SIGINT stops it cleanly (`Interrupted`).
    """
    torch.set_num_threads(1)  # 2 cores: parallel runs (--jobs) each get one
    method = get_method(settings.method)
    files = RunFiles(out, method.name, settings.seed)
    if resume and require_run:
        refuse_resume_without_run(files, out, method.name, settings.seed)
    with files.lock(), sigint_stops_training():
        if stop_requested():  # a job process told to stop before this run began
            raise Interrupted(f"{files.dir}: not started")
        if not resume:
            refuse_overwrite(files, method.name, settings.seed)
        run = Run(files, method.name, settings.seed)
        if resume and finished_before(run, method, settings.to_dict(), settings.episodes):
            return TrainResult(files, "done before", run.timing)
        env = RecordEpisodes(make_method_env(method, settings.num_envs, settings.backend,
                                             settings.env_config, settings.model))
        try:
            timing = _loop(settings, files, method, env, resume, progress, max_transitions)
        finally:
            env.close()
        return TrainResult(files, "trained", timing)


def _loop(settings: TrainSettings, files: RunFiles, method, env, resume: bool, progress: bool,
          max_transitions: int | None) -> dict[str, Any]:
    """The training loop: explore, step, observe, log each finished episode, checkpoint;
    returns the session's timings. Resumes from the checkpoint when `resume`."""
    agent = make_agent(method, env.single_observation_space.shape,
                       int(env.single_action_space.n), settings.hp, seed=settings.seed)
    rows: list[dict[str, Any]] = []
    wall_before = 0.0
    if resume and files.checkpoint.exists():
        extra = agent.restore(load_payload(files.checkpoint), str(files.checkpoint))
        done_eps = int(require(extra, "episodes", f"{files.checkpoint} (extra)"))
        rows = files.read_episodes()[:done_eps]
        if len(rows) != done_eps:
            raise ValueError(f"{files.episodes}: {len(rows)} rows, the checkpoint has {done_eps}")
        wall_before = float(extra.get("wall_s", 0.0))
    manifest = {"settings": settings.to_dict(), "method": method.name, "revision": git_revision(),
                "machine": machine(),
                "command": command_line(), "status": "running"}
    files.write_manifest(manifest)
    writer = _tensorboard(files, len(rows)) if settings.tensorboard else None

    obs, infos = env.reset(seed=train_env_seed(settings.seed, len(rows)))
    recent = deque((int(r["crashed"]) for r in rows[-100:]), maxlen=100)
    returns = deque((float(r["return"]) for r in rows[-50:]), maxlen=50)
    t0 = time.perf_counter()
    t_env = t_agent = 0.0
    bar = Progress(settings.episodes, f"{method.name} seed {settings.seed}", len(rows)) if progress else None
    last_ckpt = len(rows) // settings.checkpoint_every
    steps0 = agent.transitions
    interrupted = False
    try:
        while len(rows) < settings.episodes:
            if stop_requested():
                interrupted = True
                break
            if max_transitions is not None and agent.transitions - steps0 >= max_transitions:
                break
            ta = time.perf_counter()
            actions = agent.explore(obs)
            tb = time.perf_counter()
            next_obs, rewards, terminated, truncated, infos = env.step(actions)
            tc = time.perf_counter()
            done = np.logical_or(terminated, truncated)
            real_next = np.array(next_obs, copy=True)
            for i in np.flatnonzero(done):
                real_next[i] = infos["final_obs"][i]
            agent.observe(obs, actions, rewards, real_next, terminated, truncated)
            td = time.perf_counter()
            t_env += tc - tb
            t_agent += (tb - ta) + (td - tc)
            for _, o in env.finished:
                if len(rows) >= settings.episodes:
                    break
                row = {"return": o.episode_return, "length": o.steps, "crashed": int(o.crashed),
                       "success": int(o.success), "avg_speed": o.avg_speed,
                       "tv_intention": o.tv_intention, "episode": len(rows),
                       "env_steps": agent.transitions,
                       "wall_s": round(wall_before + time.perf_counter() - t0, 3)}
                rows.append(row)
                recent.append(row["crashed"])
                returns.append(row["return"])
                if writer is not None:
                    _log_episode(writer, row, recent)
                if bar is not None:
                    bar.update(1, ret=f"{np.mean(returns):.2f}", collisions=f"{np.mean(recent):.0%}")
            obs = next_obs
            if len(rows) // settings.checkpoint_every > last_ckpt and len(rows) < settings.episodes:
                last_ckpt = len(rows) // settings.checkpoint_every
                _checkpoint(agent, files, rows, wall_before + time.perf_counter() - t0)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
    wall = wall_before + time.perf_counter() - t0
    timing = {"wall_s": round(wall, 2), "env_s": round(t_env, 2), "agent_s": round(t_agent, 2),
              "transitions": agent.transitions, "updates": agent.updates}
    if len(rows) >= settings.episodes:
        agent.save(files.policy)
        files.write_episodes(rows)
        _checkpoint(agent, files, rows, wall)
        files.write_manifest({**manifest, "status": "done", "episodes": len(rows), **timing})
    else:
        _checkpoint(agent, files, rows, wall)
        files.write_manifest({**manifest, "status": "stopped", "episodes": len(rows),
                              "stopped_by": "SIGINT" if interrupted else "max_transitions",
                              **timing})
    if interrupted:
        raise Interrupted(f"{files.dir}: stopped at episode {len(rows)} of {settings.episodes} "
                          f"(checkpoint written)")
    return timing


def _checkpoint(agent, files: RunFiles, rows: list[dict[str, Any]], wall: float) -> None:
    # the log first: a checkpoint never refers to episodes the log lacks
    files.write_episodes(rows)
    agent.checkpoint(files.checkpoint, extra={"episodes": len(rows), "wall_s": wall})


def _tensorboard(files: RunFiles, first_episode: int):
    """The run's TensorBoard writer from `first_episode` on. A run resumed at episode k purges
    the steps >= k a killed session logged after its checkpoint (`purge_step`); a run starting
    at episode 0 removes what an earlier session (killed before its first checkpoint) left."""
    from torch.utils.tensorboard import SummaryWriter

    if first_episode == 0 and files.tensorboard.exists():
        shutil.rmtree(files.tensorboard)
    return SummaryWriter(str(files.tensorboard), purge_step=first_episode or None)


def _log_episode(writer, row: dict[str, Any], recent) -> None:
    ep = row["episode"]
    writer.add_scalar("episode/return", row["return"], ep)
    writer.add_scalar("episode/length", row["length"], ep)
    writer.add_scalar("episode/success", row["success"], ep)
    writer.add_scalar("episode/collision_rate_last100", float(np.mean(recent)), ep)
