"""`socialdrive reproduce`: train and evaluate every method over seeds; write Table II, the
reward curves and the case studies. Resumable: finished runs and evaluations are reused.

Outputs in `out/`: `table2.csv`, `table2.md`, `hypotheses.md`/`.csv` (H1-H3, when DQN, DQN-YI
and DQN-oracle are in), `reward_curves.png`, `case1.png`, `case2.png`, `case1.gif`,
`case2.gif` (on the paper's world; on another preset `cases/` instead, the preset's two scenes
drawn with seed 0 of DQN-YI (or its variants) and DQN: `case_studies.write_preset_cases`), `protocol.json` (settings,
preset, revision, progress, wall times), and `runs/`
with one folder per (method, seed) (episode logs, evaluations, policies, checkpoints).

Each method has its own seed count (`seeds`, or `seeds_for[method]`; `--protocol` sets them from
`protocols.PROTOCOLS`). The runs are ordered seed first (`protocols.seed_major`), and a piece of
the protocol can be run (`only_seeds`, `max_runs`): the tables are then written over the runs
finished so far, and the highway-env check and the case studies wait until every run is.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.methods import ABLATIONS, PAPER_METHODS, get_method, load_agent
from socialdrive.atomic import atomic_write_files
from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.intervals import episodes_to_detect
from socialdrive.provenance import command_line, git_revision
from socialdrive.runs.evaluate import EvalSettings
from socialdrive.runs.executors import check_executor, run_jobs
from socialdrive.runs.folder import ResultsFiles
from socialdrive.runs.job import evaluate_run
from socialdrive.runs.trainer import RunSpec
from socialdrive.runs.trainers import check_methods, open_run, trainer_of
from socialdrive.studies.learners.curves import reward_curves_png
from socialdrive.studies.learners.names import CASE_METHODS
from socialdrive.studies.learners.protocols import (
    get_protocol,
    recorded_preregistered,
    seed_major,
)
from socialdrive.studies.learners.table import (
    HIGHWAY,
    WALL_NOTE,
    Tables,
    check_rerun,
    highway_picks,
    render_tables,
    training_wall_s,
)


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
    sb3: bool = True  # the checks' rows (`trainers.CHECKS`: Stable-Baselines3's DQN)
    ablations: bool = False  # DQN-history, DQN-oracle, DQN-YI-ngsim -> ablations.md
    hp: Hyperparams = TABLE_I
    model: str | None = None
    env_config: dict[str, Any] = field(default_factory=dict)  # `--preset` is its "preset" key
    seeds_for: dict[str, int] = field(default_factory=dict)  # per-method seed counts
    protocol: str | None = None  # the name of the `protocols.PROTOCOLS` entry it came from
    #: seeds of one method trained together in one process (`train.train_group`; our training
    #: loop only): how the runs are executed, not what they compute. None: `DEFAULT_GROUP`
    #: with the JAX update on the batch backend, else 1
    group: int | None = None
    #: the DQN family's gradient update (`TrainSettings.update`): "jax" (the batched trainer),
    #: "torch", or "auto": the one the folder's protocol.json records (a folder's runs all come
    #: from one trainer; files written before the setting existed are torch), "jax" for a new one
    update: str = "auto"
    #: the highway-env check's episodes per evaluation (`CHECK_SIZING`): "power", "full", or
    #: "auto": the folder's protocol.json's ("full" when it predates the setting), "power" for
    #: a new folder
    highway_sizing: str = "auto"

    def __post_init__(self) -> None:
        for name in self.methods:
            get_method(name)
        check_bounds(self, {name: POSITIVE_INTEGER for name in (
            "seeds", "train_episodes", "eval_episodes", "num_envs", "eval_num_envs", "jobs",
            "checkpoint_every") + (() if self.group is None else ("group",))})
        if self.update not in ("auto", "torch", "jax"):
            raise ValueError(f"--update {self.update!r}; allowed: auto, torch, jax")
        self.out = Path(self.out)
        if self.highway_sizing not in ("auto", *CHECK_SIZING):
            raise ValueError(f"highway_sizing {self.highway_sizing!r}; allowed: auto, "
                             f"{', '.join(CHECK_SIZING)}")
        if self.update == "auto":
            self.update = recorded_update(self.out / "protocol.json")
        if self.highway_sizing == "auto":
            self.highway_sizing = recorded_setting(self.out / "protocol.json", "highway_sizing",
                                                   "full", "power", tuple(CHECK_SIZING))
        if self.group is None:
            self.group = DEFAULT_GROUP if self.update == "jax" and self.backend == "batch" else 1
        if self.group > 1 and self.backend != "batch":
            raise ValueError(f"--group {self.group}: several seeds in one process need the "
                             f"batch backend, not {self.backend!r}")
        self.seeds_for = dict(self.seeds_for)
        runs = self.all_methods() + self.checks()
        for name, n in self.seeds_for.items():
            if name not in runs:
                raise ValueError(f"--seeds-for {name!r}: not a method of this run; its "
                                 f"methods: {', '.join(runs)}")
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ValueError(f"--seeds-for {name!r}: {n!r} seeds; want a whole number >= 1")

    def all_methods(self) -> tuple[str, ...]:
        """`methods`, then (with `ablations`) the ablations not among them."""
        return self.methods + (tuple(m.name for m in ABLATIONS if m.name not in self.methods)
                               if self.ablations else ())

    def checks(self) -> tuple[str, ...]:
        """The checks on our methods it runs (`sb3`: SB3's DQN), or none."""
        return check_methods() if self.sb3 else ()

    def seed_counts(self) -> dict[str, int]:
        """Each run method's seed count, in order (the checks last, when in)."""
        names = self.all_methods() + self.checks()
        return {m: self.seeds_for.get(m, self.seeds) for m in names}

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out"], d["hp"], d["methods"] = str(self.out), self.hp.to_dict(), list(self.methods)
        d["seeds_per_method"] = self.seed_counts()
        if d["update"] == "torch":  # as protocol.json files written before it existed
            del d["update"]
        if d["group"] == 1:
            del d["group"]
        if d["highway_sizing"] == "full":  # as protocol.json files written before it existed
            del d["highway_sizing"]
        return d


#: seeds of one method per training process with the JAX update (`ReproduceSettings.group`):
#: 3.6x less CPU per seed than the torch trainer at 10 (results/bench/), where the gain levels
#: off; 20 seeds make two groups, two processes on 2 cores
DEFAULT_GROUP = 10


def recorded_update(protocol_json: Path) -> str:
    """The DQN family's update the results folder's runs were trained with: protocol.json's
    `settings.update` ("torch" when the file predates the setting), "jax" for a new folder."""
    return recorded_setting(protocol_json, "update", "torch", "jax", ("torch", "jax"))


def recorded_setting(protocol_json: Path, key: str, before: str, new: str,
                     allowed: tuple[str, ...]) -> str:
    """protocol.json's `settings[key]` (`before` when the file predates the key), `new` when
    there is no protocol.json yet: a folder keeps the settings its runs were made with."""
    if not protocol_json.is_file():
        return new
    try:
        settings = json.loads(protocol_json.read_text()).get("settings", {})
    except (OSError, ValueError, AttributeError) as exc:
        raise ValueError(f"{protocol_json}: not a protocol.json this project writes ({exc})"
                         ) from exc
    value = settings.get(key, before) if isinstance(settings, dict) else None
    if value not in allowed:
        raise ValueError(f"{protocol_json}: settings.{key} is {value!r}; want one of "
                         f"{', '.join(allowed)}")
    return value


def protocol_settings(name: str, seeds_for: dict[str, int] | None = None,
                      **kw: Any) -> ReproduceSettings:
    """The settings of `protocols.PROTOCOLS[name]`: its preset (laid under `kw["env_config"]`,
    as `--preset` under `--config`), methods and seed counts (`seeds_for` overrides one method's);
    `kw` the other settings (budgets, jobs, out, ...)."""
    p = get_protocol(name)
    for key in ("methods", "seeds", "sb3", "ablations", "protocol"):
        if key in kw:
            raise ValueError(f"--protocol {name} sets the {key}; give --seeds-for METHOD=N to "
                             f"change a method's seed count")
    counts = dict(p.seeds)
    for method, n in (seeds_for or {}).items():
        if method not in counts:
            raise ValueError(f"--seeds-for {method!r}: not a method of protocol {name}; its "
                             f"methods: {', '.join(counts)}")
        counts[method] = n
    env_config = dict(kw.pop("env_config", None) or {})
    if env_config.get("preset", p.preset) != p.preset:
        raise ValueError(f"--protocol {name} is on preset {p.preset}, not "
                         f"{env_config['preset']!r} (--preset/--config)")
    env_config["preset"] = p.preset
    if p.update is not None:
        if kw.get("update", "auto") not in ("auto", p.update):
            raise ValueError(f"--protocol {name} trains with the {p.update} update (the arm "
                             f"it is compared with); drop --update {kw['update']}")
        kw["update"] = p.update
    return ReproduceSettings(methods=p.methods, seeds_for=counts, sb3=bool(p.checks),
                             protocol=name, env_config=env_config, **kw)


HIGHWAY_CHECK_ENVS = 16  # highway-env steps its envs one by one: more envs buy nothing

#: `--quick`: small budgets, the README's main job (minutes on 2 cores)
QUICK = {"seeds": 1, "train_episodes": 150, "eval_episodes": 100, "checkpoint_every": 50}


def reproduce(settings: ReproduceSettings, log=print, executor: str = "process",
              address: str | None = None, only_seeds: tuple[int, int] | None = None,
              max_runs: int | None = None, force: bool = False) -> dict[str, Any]:
    """The protocol. `executor`, `address`: how its jobs run (`executors.run_jobs`: processes
    on this machine, or Ray tasks on the Ray at `address`, a local one when None); not a
    setting of the results, which are the same either way.

    A piece of it: `only_seeds` (lo, hi) runs only the seeds lo..hi (inclusive) of every
    method; `max_runs` at most that many jobs not finished before, then stops: first the runs
    (the first in seed-major order), then, once every run is finished, with what is left of
    the budget, the highway-env check's evaluations not on disk yet. Finished runs and
    evaluations are never run again. The tables cover the runs finished so far (and the check's
    evaluations on disk); the reward curves and the case studies wait for all.

    One writer: the results folder's lock (`ResultsFiles.lock`) is held for the whole call, so
    a second `reproduce` (or `table`) on `settings.out` is refused at once. The tables,
    hypotheses, reward curves and protocol.json are written together from one read of the runs
    at the end (`atomic.atomic_write_files`), and the outputs of an earlier state this one does
    not produce are removed. A run whose seed counts (or methods) would drop rows or runs the
    folder's earlier outputs hold is refused before any job, saying what it would drop
    (`table.check_rerun`), unless `force`."""
    check_executor(executor, address)
    if max_runs is not None and (isinstance(max_runs, bool) or not isinstance(max_runs, int)
                                 or max_runs < 0):
        raise ValueError(f"--max-runs {max_runs!r}: want a whole number >= 0")
    with ResultsFiles(settings.out).lock():
        return _reproduce(settings, log, executor, address, only_seeds, max_runs, force)


def _reproduce(settings: ReproduceSettings, log, executor: str, address: str | None,
               only_seeds: tuple[int, int] | None, max_runs: int | None,
               force: bool) -> dict[str, Any]:
    t0 = time.perf_counter()
    results = ResultsFiles(settings.out)
    # a Ray worker's working directory need not be this one (on a cluster: another machine)
    runs_dir = results.runs.resolve() if executor == "ray" else results.runs
    run = partial(run_jobs, executor=executor, address=address)
    plan = plan_runs(settings, runs_dir, only_seeds, max_runs)
    # before any job: the tables will hold the runs finished before and those run now
    for dropped in check_rerun(results.dir, _by_method(plan.finished | set(plan.todo)), force,
                               plan.counts):
        log(f"--force: dropping {dropped}")
    log(plan.describe(settings, executor, address))
    run_planned(plan, settings, runs_dir, executor, run, log)
    t_runs = time.perf_counter() - t0
    state = finished_state(settings, runs_dir, plan, results, force, log)
    if state.complete and settings.highway_check and settings.backend != HIGHWAY:
        budget = None if max_runs is None else max_runs - len(plan.todo)
        state.set_highway_check(_highway_check(settings, runs_dir, log, run, budget))
    files, remove = table_files(settings, runs_dir, state, t0, log)
    if state.complete:
        files[results.reward_curves] = reward_curves(settings, runs_dir, plan.counts)
    else:  # the curves wait for every run: an earlier state's would not be of these runs
        remove.append(results.reward_curves)
    cases = case_studies(settings, runs_dir, log) if state.complete else {}
    protocol = protocol_record(settings, state, only_seeds, max_runs, cases, t_runs,
                               time.perf_counter() - t0)
    files[results.protocol] = json.dumps(protocol, indent=2) + "\n"
    stale = [p for p in remove if p.exists()]
    atomic_write_files(files, stale)
    for path in stale:
        log(f"removed {path} (of an earlier state of the folder; this one does not produce it)")
    if state.runs:
        log(f"wrote {results.table2_csv}, {results.table2_md}"
            + (f", {results.reward_curves}" if state.complete else ""))
    return protocol


@dataclass
class Plan:
    """The protocol's runs (`every`, seed-major), those finished before (`finished`), those to
    run now (`todo`) and how many wait for a later piece (`left_out`, by `--max-runs`)."""

    counts: dict[str, int]
    every: list[tuple[str, int]]
    finished: set[tuple[str, int]]
    todo: list[tuple[str, int]]
    left_out: int
    only_seeds: tuple[int, int] | None
    max_runs: int | None

    def describe(self, settings: ReproduceSettings, executor: str, address: str | None) -> str:
        only, max_runs = self.only_seeds, self.max_runs
        return (f"{len(self.every)} runs ({', '.join(f'{m} x {n}' for m, n in self.counts.items())}); "
                f"{len(self.finished)} finished before, {len(self.todo)} to run now"
                + (f" (seeds {only[0]}-{only[1]})" if only is not None else "")
                + (f", {self.left_out} left for later (--max-runs {max_runs})"
                   if self.left_out else "")
                + f"; {settings.jobs} at a time; {settings.train_episodes} training and "
                f"{settings.eval_episodes} evaluation episodes each, backend {settings.backend}"
                + (f", preset {settings.env_config['preset']}"
                   if settings.env_config.get("preset") else "")
                + (f"; as Ray tasks ({address or f'a local Ray of {settings.jobs} CPUs'})"
                   if executor == "ray" else ""))


def plan_runs(settings: ReproduceSettings, runs_dir: Path, only_seeds: tuple[int, int] | None,
              max_runs: int | None) -> Plan:
    """The plan: every run of the protocol, which are finished (`run_finished`) and which of
    the others this piece runs (`only_seeds`, then the first `max_runs`)."""
    counts = settings.seed_counts()
    every = seed_major(counts)
    finished = {job for job in every if run_finished(settings, runs_dir, *job)}
    todo = [job for job in every if job not in finished
            and (only_seeds is None or only_seeds[0] <= job[1] <= only_seeds[1])]
    left_out = len(todo) - max_runs if max_runs is not None and len(todo) > max_runs else 0
    return Plan(counts, every, finished, todo[:len(todo) - left_out], left_out, only_seeds,
                max_runs)


def run_planned(plan: Plan, settings: ReproduceSettings, runs_dir: Path, executor: str,
                run=run_jobs, log=print) -> None:
    """The plan's jobs (each its method's trainer's: `Trainer.job`), `settings.jobs` at a
    time; one line per finished run."""
    progress = settings.jobs == 1 and executor == "process"
    jobs = [_job(settings, runs_dir, m, group[0], progress) if len(group) == 1 else
            trainer_of(m).group_job([_spec(settings, m, s) for s in group], str(runs_dir),
                                    _eval_settings(settings), progress)
            for m, group in job_groups(plan.todo, settings.group)]

    def done(r: dict[str, Any]) -> None:
        for one in r.get("runs", [r]):
            e = one["eval"]["summary"]
            log(f"  {one['method']} seed {one['seed']}: collision {e['collision_rate']:.1%}, "
                f"success {e['success_rate']:.1%}, avg reward {e['avg_reward']:.2f}")

    if jobs:
        run(jobs, settings.jobs, on_done=done)


def job_groups(todo: list[tuple[str, int]], size: int) -> list[tuple[str, list[int]]]:
    """The runs to do as jobs: (method, seeds), up to `size` seeds of one method per job for
    the methods whose trainer trains groups (`Trainer.groups`), one seed per job otherwise; in
    the order of each job's first run in `todo`."""
    jobs: list[tuple[str, list[int]]] = []
    open_group: dict[str, list[int]] = {}
    for method, seed in todo:
        if size > 1 and trainer_of(method).groups:
            group = open_group.get(method)
            if group is None or len(group) >= size:
                group = open_group[method] = []
                jobs.append((method, group))
            group.append(seed)
        else:
            jobs.append((method, [seed]))
    return jobs


@dataclass
class State:
    """What is finished on disk after the jobs: the runs (method -> seeds), their training wall
    time (our runs', all sessions), and the progress `protocol.json` records (the highway-env
    check's, once every run is finished)."""

    runs: dict[str, list[int]]
    finished: int
    total: int
    progress: dict[str, Any]
    training_wall_s: float
    check: dict[str, int] | None = None

    @property
    def complete(self) -> bool:
        return self.progress["complete"]

    def set_highway_check(self, check: dict[str, int]) -> None:
        self.check = check
        self.progress["highway_check"] = check
        self.progress["complete"] = check["finished"] == check["evaluations"]


def finished_state(settings: ReproduceSettings, runs_dir: Path, plan: Plan,
                   results: ResultsFiles, force: bool, log=print) -> State:
    """The runs finished now, read from disk again; still nothing the folder holds dropped
    (`check_rerun`)."""
    finished = {job for job in plan.every if run_finished(settings, runs_dir, *job)}
    runs = _by_method(finished, plan.counts)
    check_rerun(results.dir, runs, force, plan.counts)
    complete = len(finished) == len(plan.every)
    progress = {"finished": len(finished), "runs": len(plan.every), "complete": complete,
                "finished_per_method": {m: len(runs.get(m, [])) for m in plan.counts}}
    if not complete:
        log(f"{len(finished)} of {len(plan.every)} runs finished; rerun the same command to "
            f"continue (the highway-env check, the reward curves and the case studies wait for "
            f"all)")
    return State(runs, len(finished), len(plan.every), progress,
                 training_wall_s(runs_dir, runs))


def table_files(settings: ReproduceSettings, runs_dir: Path, state: State, t0: float,
                 log=print) -> tuple[dict[Path, str | bytes], list[Path]]:
    """The tables of the finished runs (`table.render_tables`, with this command's header):
    the files to write and those of the set to remove (all of them without a finished run)."""
    header = (f"command: `{command_line()}`  \nrevision: "
              f"`{git_revision()}`  \nwall time of this command: "
              f"{time.perf_counter() - t0:.0f} s (finished runs and evaluations are reused); "
              f"training wall time summed over the runs: {state.training_wall_s / 60:.0f} min "
              f"({settings.jobs} jobs at a time; {WALL_NOTE})"
              + ("" if state.finished == state.total else f"  \n**partial: {state.finished} of "
                 f"{state.total} runs of the protocol finished**"))
    if not state.runs:  # no finished run: no tables (check_rerun let it drop them)
        return {}, list(ResultsFiles(settings.out).tables())
    ablations = [m for m in settings.all_methods() if m not in settings.methods]
    tables: Tables = render_tables(settings.out, state.runs, ablations, "Table II, reproduced",
                                   header, settings.backend, state.check is not None,
                                   runs_dir=runs_dir, preregistered=recorded_preregistered(
                                       {"protocol": settings.protocol,
                                        "preset": settings.env_config.get("preset", "paper")},
                                       "--protocol"), check_progress=True)
    for note in tables.notes:
        log("  " + note)
    return dict(tables.files), tables.remove


def reward_curves(settings: ReproduceSettings, runs_dir: Path, counts: dict[str, int]) -> bytes:
    """reward_curves.png: the training returns of every seed of each of `settings.methods`
    and of the checks (SB3's DQN: the returns its run.json records)."""
    curves = {m: [np.asarray(trainer_of(m).training_returns(open_run(runs_dir, m, seed)))
                  for seed in range(counts[m])]
              for m in (*settings.methods, *settings.checks())}
    return reward_curves_png(curves, window=max(1, min(100, settings.train_episodes // 10)))


def case_studies(settings: ReproduceSettings, runs_dir: Path, log=print) -> dict[str, Any]:
    """The case studies (with DQN-YI among the methods): the paper's scenes on its world
    (`_cases`), else the preset's (`_preset_cases`); what protocol.json records of them."""
    preset = settings.env_config.get("preset")
    paper = preset in (None, "paper")
    if not settings.cases or not any(m in settings.methods
                                     for m in (("DQN-YI",) if paper else CASE_METHODS[:-1])):
        return {}
    if paper:
        return _cases(settings, runs_dir, log)
    return _preset_cases(settings, runs_dir, preset, log)


def protocol_record(settings: ReproduceSettings, state: State,
                    only_seeds: tuple[int, int] | None, max_runs: int | None,
                    cases: dict[str, Any], wall_s_runs: float,
                    wall_s_total: float) -> dict[str, Any]:
    """protocol.json: the settings, the preset, the revision, the progress, the piece's
    options, the wall times and what the case studies wrote."""
    return {"settings": settings.to_dict(), "protocol": settings.protocol,
            "preset": settings.env_config.get("preset"), "revision": git_revision(),
            "command": command_line(), "progress": state.progress,
            "piece": {"only_seeds": list(only_seeds) if only_seeds else None,
                      "max_runs": max_runs},
            "wall_s_runs": round(wall_s_runs, 1),
            "wall_s_training_all_runs": round(state.training_wall_s, 1),
            "wall_s_total": round(wall_s_total, 1), "cases": cases}


def _by_method(jobs: set[tuple[str, int]], counts: dict[str, int] | None = None
               ) -> dict[str, list[int]]:
    """(method, seed) pairs -> method -> its seeds, sorted, in `counts`' order (methods with
    none left out)."""
    order = list(counts) if counts is not None else sorted({m for m, _ in jobs})
    by = {m: sorted(k for mm, k in jobs if mm == m) for m in order}
    return {m: seeds for m, seeds in by.items() if seeds}


def run_finished(settings: ReproduceSettings, runs_dir: Path, method: str, seed: int) -> bool:
    """Whether the run is trained to `settings.train_episodes` and evaluated under these
    settings (its evaluation is that of the policy file on disk): its job would only read
    (its trainer says: `Trainer.is_done`)."""
    trainer = trainer_of(method)
    return trainer.is_done(trainer.run(runs_dir, seed), _spec(settings, method, seed),
                           _eval_settings(settings))


def _job(settings: ReproduceSettings, runs_dir: Path, method: str, seed: int, progress: bool):
    return trainer_of(method).job(_spec(settings, method, seed), str(runs_dir),
                                  _eval_settings(settings), progress)


def _spec(settings: ReproduceSettings, method: str, seed: int) -> RunSpec:
    ours_dqn = not trainer_of(method).check and get_method(method).algo == "dqn"
    update = settings.update if ours_dqn else "torch"  # A2C and the checks: as they are
    return RunSpec(method, seed, episodes=settings.train_episodes, num_envs=settings.num_envs,
                   backend=settings.backend, checkpoint_every=settings.checkpoint_every,
                   env_config=dict(settings.env_config), hp=settings.hp, model=settings.model,
                   update=update)


def _eval_settings(settings: ReproduceSettings) -> EvalSettings:
    return EvalSettings(settings.eval_episodes, settings.eval_num_envs, settings.backend,
                        env_config=dict(settings.env_config))


def _highway_check(settings: ReproduceSettings, runs_dir: Path, log, run=run_jobs,
                   budget: int | None = None) -> dict[str, int]:
    """Best and worst seed (by success rate) of each method, evaluated again on highway-env
    (jobs of `run`, `executors.run_jobs` by default: `settings.jobs` processes at a time; each
    evaluation is cached beside its run); `table.render_tables` notes them. At most `budget`
    evaluations not on disk yet run (None: all). Returns how many there are and how many are
    on disk now: {"evaluations": n, "finished": k}."""
    counts = settings.seed_counts()
    per_run = {m: {k: open_run(runs_dir, m, k).current_evaluation(settings.backend)["summary"]
                   for k in range(counts[m])} for m in settings.methods}
    picks = highway_picks(per_run)
    ev = {(m, k): EvalSettings(check_episodes(settings, per_run[m][k]), HIGHWAY_CHECK_ENVS,
                               HIGHWAY, env_config=dict(settings.env_config)) for m, k in picks}

    def on_disk(method: str, seed: int) -> bool:
        return (open_run(runs_dir, method, seed).evaluation(ev[method, seed], settings.model)
                is not None)

    todo = [pick for pick in picks if not on_disk(*pick)]
    later = max(0, len(todo) - budget) if budget is not None else 0
    todo = todo[:len(todo) - later]
    sizes = sorted({e.episodes for e in ev.values()})
    log(f"highway-env check: {len(picks)} evaluations of "
        f"{'-'.join(str(n) for n in sizes[::max(1, len(sizes) - 1)])} episodes "
        f"({CHECK_SIZING[settings.highway_sizing]}); {len(picks) - len(todo) - later} on disk "
        f"before, {len(todo)} to run now"
        + (f", {later} left for later (--max-runs); rerun the same command to continue"
           if later else ""))
    finished = len(picks) - len(todo) - later
    t0 = time.perf_counter()

    def done(r: dict[str, Any]) -> None:  # a line per evaluation: one can take most of an hour
        nonlocal finished
        finished += 1
        e, b = r["summary"], per_run[r["method"]][r["seed"]]
        log(f"  highway-env check {finished} of {len(picks)}: {r['method']} seed {r['seed']} "
            f"({ev[r['method'], r['seed']].episodes} episodes): success {e['success_rate']:.1%} "
            f"({settings.backend} {b['success_rate']:.1%}), collision {e['collision_rate']:.1%} "
            f"({settings.backend} {b['collision_rate']:.1%}); {time.perf_counter() - t0:.0f} s "
            f"into the check")

    if todo:
        run([partial(_evaluate_job, str(runs_dir), method, seed, ev[method, seed],
                     settings.model) for method, seed in todo], settings.jobs, on_done=done)
    return {"evaluations": len(picks), "finished": sum(on_disk(*pick) for pick in picks)}


#: what each `ReproduceSettings.highway_sizing` means (the log line says it)
CHECK_SIZING = {
    "power": "sized to see a 2-point disagreement with 80 % power at 5 %, at least "
             "HIGHWAY_CHECK_MIN, at most the batch evaluation's",
    "full": "as many as the batch evaluation",
}
#: the disagreement (a rate's difference, either way) the check is sized to see
CHECK_DELTA = 0.02
#: the fewest episodes a power-sized check evaluates
HIGHWAY_CHECK_MIN = 500


def check_episodes(settings: ReproduceSettings, batch: dict[str, Any]) -> int:
    """The highway-env check's episodes for a run whose batch evaluation is `batch` (its
    summary, over `settings.eval_episodes`): "full" that many; "power" the episodes that see
    a `CHECK_DELTA` difference in its success or collision rate (`intervals.episodes_to_detect`,
    the larger), between `HIGHWAY_CHECK_MIN` and the batch evaluation's."""
    n = settings.eval_episodes
    if settings.highway_sizing == "full":
        return n
    need = max(episodes_to_detect(float(batch[m]), n, CHECK_DELTA)
               for m in ("success_rate", "collision_rate"))
    return int(min(n, max(HIGHWAY_CHECK_MIN, math.ceil(need) if math.isfinite(need) else n)))


def _evaluate_job(runs_dir: str, method: str, seed: int, ev: EvalSettings,
                  model: str | None) -> dict[str, Any]:
    r = evaluate_run(open_run(runs_dir, method, seed), ev, model)
    return {"method": method, "seed": seed, "summary": r["summary"]}


def _cases(settings: ReproduceSettings, runs_dir: Path, log) -> dict[str, Any]:
    from socialdrive.studies.learners.case_studies import write_cases  # (pandas, rendering)

    agent = load_agent(open_run(runs_dir, "DQN-YI", 0).policy)
    return write_cases(agent, settings.out, "DQN-YI", "DQN-YI (seed 0)", model=settings.model,
                       seed=0, log=log)


def _preset_cases(settings: ReproduceSettings, runs_dir: Path, preset: str,
                  log) -> dict[str, Any]:
    """`case_studies.write_preset_cases` into `out/cases/`: seed 0 of each of `CASE_METHODS`
    in the run (DQN-YI or its variants, then DQN) on the preset's two scenes; what `cases.json`
    holds, or why it was skipped."""
    from socialdrive.studies.learners.case_studies import (  # (pandas, rendering)
        CasePolicy,
        check_case_preset,
        write_preset_cases,
    )

    try:
        check_case_preset(preset, settings.env_config)
    except ValueError as exc:
        log(f"case studies skipped: {exc}")
        return {"skipped": str(exc)}
    policies = [CasePolicy(load_agent(open_run(runs_dir, m, 0).policy), m, f"{m} (seed 0)")
                for m in CASE_METHODS if m in settings.methods]
    return write_preset_cases(policies, preset, settings.out / "cases", model=settings.model,
                              log=log, config=dict(settings.env_config))
