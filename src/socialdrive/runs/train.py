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
`Interrupted` (a KeyboardInterrupt) is raised; `--resume` continues from there.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import signal
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import check_policy_method, get_method, load_agent, make_agent
from socialdrive.agents.persistence import load_payload, require
from socialdrive.atomic import atomic_write_text
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, integer
from socialdrive.progress import Progress
from socialdrive.provenance import command_line, git_revision, machine
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.folder import RunFiles, run_manifests
from socialdrive.sim.episode_stats import RecordEpisodes

MAX_SEED = 899  # training env seeds stay below 1e9; evaluation seeds start at 2e9 (disjoint)
TRAIN_SEED_STRIDE = 1_000_003


class Interrupted(KeyboardInterrupt):
    """Stopped by SIGINT (Ctrl-C) with every run left resumable; the message says where."""


_STOP = threading.Event()


def request_stop(signum: int | None = None, frame: Any = None) -> None:
    """Ask the training loop of this process to stop at its next step (the SIGINT handler)."""
    _STOP.set()


def stop_requested() -> bool:
    return _STOP.is_set()


def clear_stop() -> None:
    """Forget an earlier stop request (a Ray worker process runs task after task)."""
    _STOP.clear()


def _is_stop_handler(handler: Any) -> bool:
    return handler is request_stop or bool(getattr(handler, "stops_training", False))


@contextmanager
def _sigint_stops_training() -> Iterator[None]:
    """Within: SIGINT only sets the stop flag, which the loop reads at every step (no exception
    in the middle of an update or a file write). Outside the main thread: nothing (signals go
    to the main thread). In a job process (`executors.run_jobs`) the flag is the process's: a SIGINT
    received before training began stops it too."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if not _is_stop_handler(previous):
        _STOP.clear()  # this call owns SIGINT: a stale flag of an earlier run does not count
    signal.signal(signal.SIGINT, request_stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)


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


def _retrain_notice(files: RunFiles, problem: str) -> None:
    """A finished run whose policy file is gone (not kept by a fresh checkout) or unreadable is
    trained again from its seed. Its evaluations become stale by their key (the policy file's
    sha256); a copy of each is kept as the before-retrain record (`RunFiles.before_retrain_file`)
    for the comparison: on the same machine the retrain is identical, on another it need not be
    (docs/runs.md, 'Seeds and resumption'). An unreadable policy file is kept aside
    (`RunFiles.unreadable_policy`)."""
    for ev in files.eval_files():
        atomic_write_text(files.before_retrain_file(ev.stem.removeprefix("eval_")),
                          ev.read_text())
    files.checkpoint.unlink(missing_ok=True)
    if files.policy.exists():
        files.policy.replace(files.unreadable_policy)
    print(f"{files.dir}: finished, but {files.policy.name} {problem}: training it again from "
          f"its seed (identical on the same machine, not necessarily on another)", flush=True)


def _policy_problem(files: RunFiles, method) -> str | None:
    """None when the run's policy file loads and is a policy of `method`; else what is wrong."""
    if not files.policy.is_file():
        return "is missing"
    try:
        check_policy_method(load_agent(files.policy), method, files.policy)
    except (ValueError, OSError) as exc:
        return f"is unreadable ({exc})"
    return None


def _refuse_resume_without_run(files: RunFiles, out: str | Path, method: str, seed: int) -> None:
    """`train --resume` continues a run: a folder without one is an error (another --method or
    --seed than the run's would otherwise start a new run silently)."""
    if files.manifest.exists():
        return
    others = []
    for manifest in run_manifests(out, seed):
        try:
            others.append(str(json.loads(manifest.read_text()).get("method")))
        except (ValueError, OSError, AttributeError):
            others.append(manifest.parent.parent.name)
    hint = (f"; {out} holds runs of seed {seed} of: {', '.join(others)} (--method must be the "
            f"run's)" if others else "")
    raise ValueError(f"--resume: {files.dir} holds no run of {method} seed {seed} to continue"
                     f"{hint}; drop --resume to start a new run")


def train(settings: TrainSettings, out: str | Path, resume: bool = False, progress: bool = True,
          max_transitions: int | None = None, require_run: bool = False) -> RunFiles:
    """Train `settings.method` for `settings.episodes` episodes; returns the run's files.

    `max_transitions` stops early (benchmarks, tests): the run is then left resumable.
    `require_run` (with `resume`; the CLI's `--resume`): the folder must hold a run to continue.
    Holds the run folder's lock throughout; SIGINT stops it cleanly (`Interrupted`).
    """
    torch.set_num_threads(1)  # 2 cores: parallel runs (--jobs) each get one
    method = get_method(settings.method)
    files = RunFiles(out, method.name, settings.seed)
    if resume and require_run:
        _refuse_resume_without_run(files, out, method.name, settings.seed)
    with files.lock(), _sigint_stops_training():
        if stop_requested():  # a job process told to stop before this run began
            raise Interrupted(f"{files.dir}: not started")
        return _train_locked(settings, files, method, resume, progress, max_transitions)


def _train_locked(settings: TrainSettings, files: RunFiles, method, resume: bool, progress: bool,
                  max_transitions: int | None) -> RunFiles:
    files.status = "trained"  # type: ignore[attr-defined]
    if not resume and any(p.exists() for p in (files.checkpoint, files.manifest, files.policy)):
        raise ValueError(f"{files.dir} already holds a run of {method.name} seed {settings.seed}: "
                         f"pass --resume to continue it, or another --out")
    if resume and files.manifest.exists():
        before = files.read_manifest()
        _check_same_run(before.get("settings", {}), settings.to_dict(), files)
        if before.get("status") == "done" and before.get("episodes", 0) >= settings.episodes:
            problem = _policy_problem(files, method)
            if problem is None:
                files.timing = {k: before.get(k) for k in _TIMING_KEYS}  # type: ignore[attr-defined]
                files.status = "done before"  # type: ignore[attr-defined]
                return files
            _retrain_notice(files, problem)
    env = RecordEpisodes(make_method_env(method, settings.num_envs, settings.backend, settings.env_config, settings.model))
    try:
        return _loop(settings, files, method, env, resume, progress, max_transitions)
    finally:
        env.close()


def _loop(settings: TrainSettings, files: RunFiles, method, env, resume: bool, progress: bool,
          max_transitions: int | None) -> RunFiles:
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
    files.timing = timing  # type: ignore[attr-defined]
    if interrupted:
        files.status = "stopped"  # type: ignore[attr-defined]
        raise Interrupted(f"{files.dir}: stopped at episode {len(rows)} of {settings.episodes} "
                          f"(checkpoint written)")
    return files


_TIMING_KEYS = ("wall_s", "env_s", "agent_s", "transitions", "updates")
#: settings a resumed run may change (a longer run continues a shorter one)
_RESUMABLE_CHANGES = {"episodes", "checkpoint_every", "tensorboard"}


def settings_differ(before: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """The settings (`TrainSettings.to_dict()` keys) in which the run on disk (`before`) is
    another experiment than `now`: those a resumed run may not change."""
    return sorted(k for k in set(before) | set(now)
                  if k not in _RESUMABLE_CHANGES and before.get(k) != now.get(k))


def _check_same_run(before: dict[str, Any], now: dict[str, Any], files: RunFiles) -> None:
    """A resumed run must be the same experiment: say which settings contradict the one on disk."""
    differ = settings_differ(before, now)
    if differ:
        detail = ", ".join(f"{k}: {before.get(k)!r} on disk, {now.get(k)!r} now" for k in differ)
        raise ValueError(f"{files.manifest}: cannot resume with different settings ({detail}); "
                         f"use another --out to start a new run")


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
