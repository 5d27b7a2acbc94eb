"""Train one (method, seed): a readable single-purpose loop over a vector environment.

Each vector step gives `num_envs` transitions; the agent learns from them (the DQNs keep one
gradient update per transition, as with one environment; A2C one update per rollout). The
run writes, under `<out>/<method>/seed<k>/`: `episodes.csv` (one row per training episode),
`checkpoint.pt` every `checkpoint_every` episodes (atomic), `policy.pt` at the end,
TensorBoard scalars in `tb/`, and `run.json` (settings, revision, status, timings).

Resuming (`resume=True`) restores the checkpoint (networks, optimiser, replay memory, random
states, counters) and the episode log up to it, and starts fresh episodes from a seed derived
from (seed, episodes done): a killed run loses at most one checkpoint interval.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import get_method, make_agent
from socialdrive.agents.persistence import load_payload
from socialdrive.experiments.envs import make_method_env
from socialdrive.experiments.run_files import RunFiles
from socialdrive.provenance import command_line, git_revision, machine

MAX_SEED = 899  # training env seeds stay below 1e9; evaluation seeds start at 2e9 (disjoint)
TRAIN_SEED_STRIDE = 1_000_003


def train_env_seed(seed: int, episodes_done: int) -> int:
    """The env seed a run of training seed `seed` resets with after `episodes_done` episodes."""
    return seed * TRAIN_SEED_STRIDE + episodes_done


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
        for name in ("episodes", "num_envs", "checkpoint_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) \
                or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {self.seed!r}")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["hp"] = self.hp.to_dict()
        return d


class _EpisodeTracker:
    """Per-env running return, length and speed; finished episodes as log rows."""

    def __init__(self, n: int) -> None:
        self.ret = np.zeros(n)
        self.len = np.zeros(n, dtype=int)
        self.speed = np.zeros(n)

    def step(self, rewards, speeds) -> None:
        self.ret += rewards
        self.len += 1
        self.speed += speeds

    def finish(self, i: int, info: dict[str, Any]) -> dict[str, Any]:
        row = {"return": float(self.ret[i]), "length": int(self.len[i]),
               "crashed": int(bool(info["crashed"][i])), "success": int(bool(info["success"][i])),
               "avg_speed": float(self.speed[i] / max(self.len[i], 1)),
               "tv_intention": str(info["tv_intention"][i])}
        self.ret[i], self.len[i], self.speed[i] = 0.0, 0, 0.0
        return row


def _step_speeds(infos: dict[str, Any], done: np.ndarray) -> np.ndarray:
    speeds = np.asarray(infos["speed"], dtype=float).copy()
    if done.any():
        final = np.asarray(infos["final_info"]["speed"], dtype=float)
        speeds[done] = final[done]
    return speeds


def _retrain_notice(files: RunFiles) -> None:
    """A finished run whose policy file is gone (not kept by a fresh checkout) is trained again
    from its seed. Its evaluations are moved aside (`eval_<backend>.before-retrain.json`) so
    that they are redone and can be compared: on the same machine the retrain is identical, on
    another it need not be (docs/DESIGN.md, 'Seeds, resumption')."""
    for ev in files.dir.glob("eval_*.json"):
        if not ev.name.endswith(".before-retrain.json"):
            ev.replace(ev.with_name(ev.stem + ".before-retrain.json"))
    files.checkpoint.unlink(missing_ok=True)
    print(f"{files.dir}: finished, but {files.policy.name} is missing: training it again from "
          f"its seed (identical on the same machine, not necessarily on another)", flush=True)


def train(s: TrainSettings, out: str | Path, resume: bool = False, progress: bool = True,
          max_transitions: int | None = None) -> RunFiles:
    """Train `s.method` for `s.episodes` episodes; returns the run's files.

    `max_transitions` stops early (benchmarks, tests): the run is then left resumable.
    """
    torch.set_num_threads(1)  # 2 cores: parallel runs (--jobs) each get one
    method = get_method(s.method)
    files = RunFiles(out, method.name, s.seed)
    if files.checkpoint.exists() and not resume:
        raise ValueError(f"{files.dir} already holds a run of {method.name} seed {s.seed}: "
                         f"pass --resume to continue it, or another --out")
    if resume and files.manifest.exists():
        before = files.read_manifest()
        _check_same_run(before.get("settings", {}), s.to_dict(), files)
        if before.get("status") == "done" and before.get("episodes", 0) >= s.episodes:
            if files.policy.is_file():
                files.timing = {k: before.get(k) for k in _TIMING_KEYS}  # type: ignore[attr-defined]
                return files
            _retrain_notice(files)
    env = make_method_env(method, s.num_envs, s.backend, s.env_config, s.model)
    agent = make_agent(method, env.single_observation_space.shape,
                       int(env.single_action_space.n), s.hp, seed=s.seed)
    rows: list[dict[str, Any]] = []
    wall_before = 0.0
    if resume and files.checkpoint.exists():
        extra = agent.restore(load_payload(files.checkpoint), str(files.checkpoint))
        done_eps = int(extra["episodes"])
        rows = files.read_episodes()[:done_eps]
        if len(rows) != done_eps:
            raise ValueError(f"{files.episodes}: {len(rows)} rows, the checkpoint has {done_eps}")
        wall_before = float(extra.get("wall_s", 0.0))
    manifest = {"settings": s.to_dict(), "method": method.name, "revision": git_revision(),
                "machine": machine(),
                "command": command_line(), "status": "running"}
    files.write_manifest(manifest)
    writer = _tensorboard(files, len(rows)) if s.tensorboard else None

    n_env = s.num_envs
    obs, infos = env.reset(seed=train_env_seed(s.seed, len(rows)))
    tracker = _EpisodeTracker(n_env)
    recent = deque((int(r["crashed"]) for r in rows[-100:]), maxlen=100)
    returns = deque((float(r["return"]) for r in rows[-50:]), maxlen=50)
    t0 = time.perf_counter()
    t_env = t_agent = 0.0
    bar = _progress(progress, s, method.name, len(rows))
    last_ckpt = len(rows) // s.checkpoint_every
    steps0 = agent.transitions
    try:
        while len(rows) < s.episodes:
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
            tracker.step(rewards, _step_speeds(infos, done))
            for i in np.flatnonzero(done):
                if len(rows) >= s.episodes:
                    break
                row = tracker.finish(i, infos["final_info"])
                row.update(episode=len(rows), env_steps=agent.transitions,
                           wall_s=round(wall_before + time.perf_counter() - t0, 3))
                rows.append(row)
                recent.append(row["crashed"])
                returns.append(row["return"])
                if writer is not None:
                    _log_episode(writer, row, recent)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(ret=f"{np.mean(returns):.2f}",
                                    collisions=f"{np.mean(recent):.0%}")
            obs = next_obs
            if len(rows) // s.checkpoint_every > last_ckpt and len(rows) < s.episodes:
                last_ckpt = len(rows) // s.checkpoint_every
                _checkpoint(agent, files, rows, wall_before + time.perf_counter() - t0)
    finally:
        if bar is not None:
            bar.close()
        if writer is not None:
            writer.close()
        env.close()
    wall = wall_before + time.perf_counter() - t0
    timing = {"wall_s": round(wall, 2), "env_s": round(t_env, 2), "agent_s": round(t_agent, 2),
              "transitions": agent.transitions, "updates": agent.updates}
    if len(rows) >= s.episodes:
        agent.save(files.policy)
        files.write_episodes(rows)
        _checkpoint(agent, files, rows, wall)
        files.write_manifest({**manifest, "status": "done", "episodes": len(rows), **timing})
    else:
        _checkpoint(agent, files, rows, wall)
        files.write_manifest({**manifest, "status": "stopped", "episodes": len(rows), **timing})
    files.timing = timing  # type: ignore[attr-defined]
    return files


_TIMING_KEYS = ("wall_s", "env_s", "agent_s", "transitions", "updates")
#: settings a resumed run may change (a longer run continues a shorter one)
_RESUMABLE_CHANGES = {"episodes", "checkpoint_every", "tensorboard"}


def _check_same_run(before: dict[str, Any], now: dict[str, Any], files: RunFiles) -> None:
    """A resumed run must be the same experiment: say which settings contradict the one on disk."""
    differ = sorted(k for k in set(before) | set(now)
                    if k not in _RESUMABLE_CHANGES and before.get(k) != now.get(k))
    if differ:
        detail = ", ".join(f"{k}: {before.get(k)!r} on disk, {now.get(k)!r} now" for k in differ)
        raise ValueError(f"{files.manifest}: cannot resume with different settings ({detail}); "
                         f"use another --out to start a new run")


def _checkpoint(agent, files: RunFiles, rows: list[dict[str, Any]], wall: float) -> None:
    # the log first: a checkpoint never refers to episodes the log lacks
    files.write_episodes(rows)
    agent.checkpoint(files.checkpoint, extra={"episodes": len(rows), "wall_s": wall})


def _progress(enabled: bool, s: TrainSettings, name: str, initial: int):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=s.episodes, initial=initial, desc=f"{name} seed {s.seed}", unit="ep",
                dynamic_ncols=True)


def _tensorboard(files: RunFiles, first_episode: int):
    from torch.utils.tensorboard import SummaryWriter

    return SummaryWriter(str(files.tensorboard), purge_step=first_episode or None)


def _log_episode(writer, row: dict[str, Any], recent) -> None:
    ep = row["episode"]
    writer.add_scalar("episode/return", row["return"], ep)
    writer.add_scalar("episode/length", row["length"], ep)
    writer.add_scalar("episode/success", row["success"], ep)
    writer.add_scalar("episode/collision_rate_last100", float(np.mean(recent)), ep)
