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
from contextlib import ExitStack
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
           "train_env_seed", "train_group"]


def train_env_seed(seed: int, episodes_done: int) -> int:
    """The env seed a run of training seed `seed` resets with after `episodes_done` episodes."""
    return seed * TRAIN_SEED_STRIDE + episodes_done


#: the gradient updates a run may use (`TrainSettings.update`)
UPDATES = ("torch", "jax")
#: TrainSettings' declared bounds (`socialdrive.bounds`)
TRAIN_BOUNDS = {"seed": integer(0, MAX_SEED), "episodes": POSITIVE_INTEGER,
                "num_envs": POSITIVE_INTEGER, "checkpoint_every": POSITIVE_INTEGER}


def default_update(method: str, out: str | Path, resumed_seed: int | None = None) -> str:
    """The `train` command's update when none is given: "jax" (the batched trainer) for the
    DQN family, "torch" for the others; for a resumed run (`resumed_seed`), the one its
    run.json records (a run continues with the trainer it started with)."""
    m = get_method(method)
    files = None if resumed_seed is None else RunFiles(out, m.name, resumed_seed)
    if files is not None and files.manifest.is_file():
        recorded = files.read_manifest().get("settings")
        if isinstance(recorded, dict):
            return str(recorded.get("update", "torch"))
    return "jax" if m.algo == "dqn" else "torch"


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
    #: the gradient update: "torch" (`DQNAgent.update`, the reference the JAX update is tested
    #: against) or "jax" (the DQN family only: `agents.jax_group`, the seeds of a group in one
    #: call; the same algorithm, other numbers). The commands' default is "jax" for the DQN
    #: family (`default_update`, `ReproduceSettings.update`)
    update: str = "torch"

    def __post_init__(self) -> None:
        method = get_method(self.method)
        check_bounds(self, TRAIN_BOUNDS)
        if self.update not in UPDATES:
            raise ValueError(f"update {self.update!r}; allowed: {', '.join(UPDATES)}")
        if self.update == "jax" and method.algo != "dqn":
            raise ValueError(f"update 'jax' trains the DQN family; {method.name} is "
                             f"{method.algo!r}")

    def to_dict(self) -> dict[str, Any]:
        """The settings as run.json records them; `update` only when it is not "torch" (the
        run.json files written before it existed are torch runs)."""
        d = dataclasses.asdict(self)
        d["hp"] = self.hp.to_dict()
        if d["update"] == "torch":
            del d["update"]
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
    return train_group([settings], out, resume, progress, max_transitions, require_run)[0]


#: the settings the seeds of one group share (everything but the seed)
GROUP_KEYS = ("method", "episodes", "num_envs", "backend", "checkpoint_every", "env_config",
              "hp", "model", "tensorboard", "update")


def train_group(group: list[TrainSettings], out: str | Path, resume: bool = False,
                progress: bool = True, max_transitions: int | None = None,
                require_run: bool = False) -> list[TrainResult]:
    """Train the seeds of one (method, settings) group in lockstep on one vector env of
    S x `num_envs` envs: seed k's envs are its block, seeded as its own run's
    (`train_env_seed`), so each seed plays the episodes, draws the actions and learns the
    updates it would alone (`train` is a group of one): its run folder is the one `train`
    writes, whatever its companions. A seed stops at its own last episode; its envs then idle.

    Holds every seed's run-folder lock throughout; SIGINT stops every seed cleanly
    (`Interrupted`, after each one's checkpoint).
    """
    if not group:
        raise ValueError("train_group: no settings")
    first = group[0]
    for s in group[1:]:
        differ = [k for k in GROUP_KEYS if getattr(s, k) != getattr(first, k)]
        if differ:
            raise ValueError(f"train_group: the seeds of a group share their settings; seed "
                             f"{s.seed} differs from seed {first.seed} in {', '.join(differ)}")
    seeds = [s.seed for s in group]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"train_group: a seed is repeated ({seeds})")
    if len(group) > 1 and first.backend != "batch":
        raise ValueError(f"train_group: several seeds in one process need the batch backend, "
                         f"not {first.backend!r}")
    torch.set_num_threads(1)  # 2 cores: parallel runs (--jobs) each get one
    method = get_method(first.method)
    files = [RunFiles(out, method.name, s.seed) for s in group]
    if resume and require_run:
        for f, s in zip(files, group, strict=True):
            refuse_resume_without_run(f, out, method.name, s.seed)
    with ExitStack() as stack:
        for f in files:
            stack.enter_context(f.lock())
        stack.enter_context(sigint_stops_training())
        if stop_requested():  # a job process told to stop before this run began
            raise Interrupted(f"{files[0].dir}: not started")
        results: list[TrainResult | None] = [None] * len(group)
        todo = []
        for k, (f, s) in enumerate(zip(files, group, strict=True)):
            if not resume:
                refuse_overwrite(f, method.name, s.seed)
            run = Run(f, method.name, s.seed)
            if resume and finished_before(run, method, s.to_dict(), s.episodes):
                results[k] = TrainResult(f, "done before", run.timing)
            else:
                todo.append(k)
        if todo:
            env = RecordEpisodes(make_method_env(method, len(todo) * first.num_envs,
                                                 first.backend, first.env_config, first.model))
            try:
                timings = _loop([group[k] for k in todo], [files[k] for k in todo], method, env,
                                resume, progress, max_transitions)
            finally:
                env.close()
            for k, timing in zip(todo, timings, strict=True):
                results[k] = TrainResult(files[k], "trained", timing)
    return [r for r in results if r is not None]


class _SeedRun:
    """One seed of a group: its agent, its episode log and what the loop keeps of it."""

    def __init__(self, settings: TrainSettings, files: RunFiles, method, env, resume: bool,
                 block: slice) -> None:
        self.settings, self.files, self.block = settings, files, block
        self.agent = make_agent(method, env.single_observation_space.shape,
                                int(env.single_action_space.n), settings.hp, seed=settings.seed)
        self.rows: list[dict[str, Any]] = []
        self.wall_before = 0.0
        if resume and files.checkpoint.exists():
            extra = self.agent.restore(load_payload(files.checkpoint), str(files.checkpoint))
            done_eps = int(require(extra, "episodes", f"{files.checkpoint} (extra)"))
            self.rows = files.read_episodes()[:done_eps]
            if len(self.rows) != done_eps:
                raise ValueError(f"{files.episodes}: {len(self.rows)} rows, the checkpoint has "
                                 f"{done_eps}")
            self.wall_before = float(extra.get("wall_s", 0.0))
        self.manifest = {"settings": settings.to_dict(), "method": method.name,
                         "revision": git_revision(), "machine": machine(),
                         "command": command_line(), "status": "running"}
        files.write_manifest(self.manifest)
        self.writer = _tensorboard(files, len(self.rows)) if settings.tensorboard else None
        self.recent = deque((int(r["crashed"]) for r in self.rows[-100:]), maxlen=100)
        self.returns = deque((float(r["return"]) for r in self.rows[-50:]), maxlen=50)
        self.last_ckpt = len(self.rows) // settings.checkpoint_every
        self.steps0 = self.agent.transitions
        self.t_env = self.t_agent = 0.0
        self.active = len(self.rows) < settings.episodes
        self.stopped_by: str | None = None
        self.timing: dict[str, Any] = {}
        #: writes the learner's state into `agent` before it is saved (the loop sets it)
        self.sync: Any = lambda: None

    def env_seeds(self) -> list[int]:
        """The seeds its envs reset with: its own run's (`train_env_seed`), env i at + i."""
        first = train_env_seed(self.settings.seed, len(self.rows))
        return [first + i for i in range(self.settings.num_envs)]

    def log(self, outcome, t0: float) -> dict[str, Any] | None:
        """Append the episode `outcome` ended (None when the seed has all its episodes)."""
        if len(self.rows) >= self.settings.episodes:
            return None
        o = outcome
        row = {"return": o.episode_return, "length": o.steps, "crashed": int(o.crashed),
               "success": int(o.success), "avg_speed": o.avg_speed,
               "tv_intention": o.tv_intention, "episode": len(self.rows),
               "env_steps": self.agent.transitions,
               "wall_s": round(self.wall_before + time.perf_counter() - t0, 3)}
        self.rows.append(row)
        self.recent.append(row["crashed"])
        self.returns.append(row["return"])
        if self.writer is not None:
            _log_episode(self.writer, row, self.recent)
        return row

    def checkpoint_if_due(self, t0: float) -> None:
        s, n = self.settings, len(self.rows)
        if n // s.checkpoint_every > self.last_ckpt and n < s.episodes:
            self.last_ckpt = n // s.checkpoint_every
            self.sync()
            _checkpoint(self.agent, self.files, self.rows, self.wall_before + time.perf_counter() - t0)

    def finish(self, t0: float) -> None:
        """Its last writes: the policy and "done" when it has all its episodes, else a
        checkpoint and "stopped" (`stopped_by`)."""
        self.active = False
        self.sync()
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        wall = self.wall_before + time.perf_counter() - t0
        self.timing = {"wall_s": round(wall, 2), "env_s": round(self.t_env, 2),
                       "agent_s": round(self.t_agent, 2), "transitions": self.agent.transitions,
                       "updates": self.agent.updates}
        files, rows = self.files, self.rows
        if len(rows) >= self.settings.episodes:
            self.agent.save(files.policy)
            files.write_episodes(rows)
            _checkpoint(self.agent, files, rows, wall)
            files.write_manifest({**self.manifest, "status": "done", "episodes": len(rows),
                                  **self.timing})
        else:
            _checkpoint(self.agent, files, rows, wall)
            files.write_manifest({**self.manifest, "status": "stopped", "episodes": len(rows),
                                  "stopped_by": self.stopped_by or "max_transitions",
                                  **self.timing})


class _EachAgent:
    """The seeds' agents learning each on its own (`Agent.explore`, `Agent.observe`: the torch
    update); the interface `agents.jax_group.JaxGroup` has for the JAX update."""

    def __init__(self, agents: list) -> None:
        self.agents = agents

    def explore(self, obs: np.ndarray, live: list[int]) -> list[np.ndarray]:
        """Seed k's actions on its envs' observations obs[k], for each k of `live`."""
        return [self.agents[k].explore(obs[k]) for k in live]

    def observe(self, live: list[int], obs, actions, rewards, next_obs, terminated,
                truncated) -> None:
        """Seed live[i]'s transitions (obs[i], actions[i], ...) into its agent."""
        for i, k in enumerate(live):
            self.agents[k].observe(obs[i], actions[i], rewards[i], next_obs[i], terminated[i],
                                   truncated[i])

    def sync(self, k: int) -> None:
        """Nothing: the agents hold their own state."""


def _loop(group: list[TrainSettings], files: list[RunFiles], method, env, resume: bool,
          progress: bool, max_transitions: int | None) -> list[dict[str, Any]]:
    """The training loop of a group: explore, step, observe, log each finished episode,
    checkpoint; returns each seed's session timings. Resumes from the checkpoints when
    `resume`. Seed k's envs are columns k * num_envs ... (k + 1) * num_envs - 1."""
    n = group[0].num_envs
    runs = [_SeedRun(s, f, method, env, resume, slice(k * n, (k + 1) * n))
            for k, (s, f) in enumerate(zip(group, files, strict=True))]
    seeds: Any = [e for r in runs for e in r.env_seeds()]
    obs, infos = env.reset(seed=seeds[0] if len(runs) == 1 else seeds)  # one run: as always
    t0 = time.perf_counter()
    total = sum(s.episodes for s in group)
    done_before = sum(len(r.rows) for r in runs)
    desc = (f"{method.name} seed {group[0].seed}" if len(runs) == 1
            else f"{method.name} seeds {','.join(str(s.seed) for s in group)}")
    bar = Progress(total, desc, done_before) if progress else None
    idle = np.ones(len(runs) * n, dtype=np.int64)  # IDLE: the envs of a finished seed
    agents = [r.agent for r in runs]
    if group[0].update == "jax":
        from socialdrive.agents.jax_group import JaxGroup

        learners: Any = JaxGroup(agents)
    else:
        learners = _EachAgent(agents)
    for k, r in enumerate(runs):
        r.sync = lambda k=k: learners.sync(k)

    def blocks(x: np.ndarray) -> np.ndarray:  # (S * n, ...) -> (S, n, ...): seed k's envs
        return x.reshape(len(runs), n, *x.shape[1:])

    interrupted = False
    try:
        while any(r.active for r in runs):
            if stop_requested():
                interrupted = True
                break
            for r in runs:
                if (r.active and max_transitions is not None
                        and r.agent.transitions - r.steps0 >= max_transitions):
                    r.finish(t0)
            live_k = [k for k, r in enumerate(runs) if r.active]
            if not live_k:
                break
            live = [runs[k] for k in live_k]
            actions = idle.copy()
            ta = time.perf_counter()
            for r, a in zip(live, learners.explore(blocks(obs), live_k), strict=True):
                actions[r.block] = a
            tb = time.perf_counter()
            next_obs, rewards, terminated, truncated, infos = env.step(actions)
            t_step = time.perf_counter() - tb
            done = np.logical_or(terminated, truncated)
            real_next = np.array(next_obs, copy=True)
            for i in np.flatnonzero(done):
                real_next[i] = infos["final_obs"][i]
            tc = time.perf_counter()
            learners.observe(live_k, *(blocks(x)[live_k] for x in (
                obs, actions, rewards, real_next, terminated, truncated)))
            t_agent = (tb - ta) + (time.perf_counter() - tc)
            for r in live:  # the shared calls' time, split over the seeds they served
                r.t_agent += t_agent / len(live)
                r.t_env += t_step / len(live)
            for i, o in env.finished:
                r = runs[i // n]
                if not r.active:
                    continue
                row = r.log(o, t0)
                if row is not None and bar is not None:
                    bar.update(1, ret=f"{np.mean(r.returns):.2f}",
                               collisions=f"{np.mean(r.recent):.0%}")
            obs = next_obs
            for r in live:
                if len(r.rows) >= r.settings.episodes:
                    r.finish(t0)
                else:
                    r.checkpoint_if_due(t0)
    finally:
        if bar is not None:
            bar.close()
        for r in runs:
            if r.writer is not None:
                r.writer.close()
                r.writer = None
    for r in runs:
        if r.active:  # stopped by SIGINT
            r.stopped_by = "SIGINT"
            r.finish(t0)
    if interrupted:
        where = "; ".join(f"{r.files.dir}: stopped at episode {len(r.rows)} of "
                          f"{r.settings.episodes}" for r in runs
                          if len(r.rows) < r.settings.episodes)
        raise Interrupted(f"{where} (checkpoint written)")
    return [r.timing for r in runs]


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
