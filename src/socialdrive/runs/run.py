"""A run folder read through its format: whether a run is trained, what it scored, what it cost.

`Run` is the one reader of what a run folder's files say (`folder.RunFiles` names the files
and does their raw I/O): the manifest's status, episode count, settings and timings
(`run.json`), the evaluations (`eval_<backend>.json`, each keyed by the policy file's sha256
and the evaluation settings, `eval_key`), the before-retrain records, and which runs a runs
folder holds (`find_runs`). Training (`train.py`, `sb3_check.py`) and evaluation
(`job.evaluate_run`) write these files; the tables, `reproduce` and the resume rules read them
here.

A run's policy file is `policy.pt`, or the file its trainer names (SB3's `model.zip`:
`trainer.Trainer.run`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from socialdrive.runs.folder import RunFiles, file_sha256, method_slug, run_manifests

if TYPE_CHECKING:  # only named here: a reader of run folders does not import the simulator
    from socialdrive.runs.evaluate import EvalSettings

#: the manifest keys of a training session's timings (`train`)
TIMING_KEYS = ("wall_s", "env_s", "agent_s", "transitions", "updates")
#: settings a resumed run may change (a longer run continues a shorter one)
RESUMABLE_CHANGES = frozenset({"episodes", "checkpoint_every", "tensorboard"})
#: the keys of an evaluation's summary that a retrain comparison shows
RETRAIN_KEYS = ("collision_rate", "success_rate", "avg_reward", "avg_speed")


def eval_key(ev: EvalSettings, model: str | None, policy_sha256: str) -> dict[str, Any]:
    """The evaluation cache's key: the policy file's sha256 and the evaluation settings."""
    return {"episodes": ev.episodes, "num_envs": ev.num_envs, "seed": ev.seed,
            "env_config": ev.env_config, "model": model, "policy_sha256": policy_sha256}


def read_evaluation(path: Path) -> dict[str, Any] | None:
    """An evaluation file as written by `job.evaluate_run`, or None when there is none."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}); delete it to "
                         f"re-evaluate") from exc


#: the value a setting has where run.json leaves it out (`TrainSettings.to_dict`)
IMPLIED_SETTINGS = {"update": "torch"}


def setting(settings: dict[str, Any], key: str) -> Any:
    """`settings[key]`, or the value its absence means (`IMPLIED_SETTINGS`), or None."""
    return settings.get(key, IMPLIED_SETTINGS.get(key))


def settings_differ(before: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """The settings (`TrainSettings.to_dict()` keys) in which the run on disk (`before`) is
    another experiment than `now`: those a resumed run may not change."""
    return sorted(k for k in set(before) | set(now)
                  if k not in RESUMABLE_CHANGES and setting(before, k) != setting(now, k))


class Run:
    """One (method, seed) run folder, read through its format.

    `policy` is the file its evaluations are keyed by (default `files.policy`); `seed` is None
    for a folder given by path (`socialdrive evaluate --run`)."""

    def __init__(self, files: RunFiles, method: str, seed: int | None = None,
                 policy: Path | None = None) -> None:
        self.files = files
        self.method = method
        self.seed = seed
        self.policy = files.policy if policy is None else policy

    @property
    def dir(self) -> Path:
        return self.files.dir

    # ------------------------------------------------------------------ run.json
    def exists(self) -> bool:
        """Whether the folder holds a run (its manifest)."""
        return self.files.is_run()

    def manifest(self) -> dict[str, Any]:
        """The run's manifest (read now: a run being trained rewrites it); FileNotFoundError
        when there is none, ValueError naming it when it is not a run's JSON object."""
        return self.files.read_manifest()

    @property
    def status(self) -> str | None:
        """The manifest's status ("running", "stopped", "done"); None without a manifest (or
        one that records none: SB3's)."""
        return self.manifest().get("status") if self.exists() else None

    @property
    def episodes_done(self) -> int:
        """The training episodes the manifest records (0 when it records none)."""
        return int(self.manifest().get("episodes", 0)) if self.exists() else 0

    @property
    def settings(self) -> dict[str, Any]:
        """The training settings the manifest records (`TrainSettings.to_dict()`), or {}."""
        return self.manifest().get("settings", {}) if self.exists() else {}

    @property
    def train_episodes(self) -> int | None:
        """The training episodes asked for (`settings.episodes`), None when not recorded."""
        return self.settings.get("episodes")

    @property
    def timing(self) -> dict[str, Any]:
        """The last training session's timings (`TIMING_KEYS`; None where not recorded)."""
        m = self.manifest()
        return {k: m.get(k) for k in TIMING_KEYS}

    @property
    def training_wall_s(self) -> float:
        """Training wall time over the run's sessions (resumes included), from run.json."""
        return float(self.manifest().get("wall_s", 0.0))

    def settings_differ(self, now: dict[str, Any]) -> list[str]:
        """The settings in which this run is another experiment than `now` (`settings_differ`)."""
        return settings_differ(self.settings, now)

    def is_trained(self, now: dict[str, Any], episodes: int) -> bool:
        """Whether training is done to `episodes` episodes with the settings `now`
        (`TrainSettings.to_dict()`, up to the settings a resume may change)."""
        return (self.status == "done" and self.episodes_done >= episodes
                and not self.settings_differ(now))

    # ------------------------------------------------------------------ evaluations
    def evaluation(self, ev: EvalSettings, model: str | None = None) -> dict[str, Any] | None:
        """The evaluation written beside the run for its policy file (by its sha256) and these
        settings, or None (an evaluation of another policy file, e.g. before a retrain, is
        stale)."""
        cached = read_evaluation(self.files.eval_file(ev.backend))
        if cached is None or not self.policy.is_file():
            return None
        key = eval_key(ev, model, file_sha256(self.policy))
        return cached if cached.get("settings") == key else None

    def current_evaluation(self, backend: str) -> dict[str, Any] | None:
        """The run's evaluation on `backend`, whatever its settings, when it belongs to the
        policy file on disk (by its sha256); None when there is none; ValueError naming the
        run when it is stale (the tables read every run this way)."""
        path = self.files.eval_file(backend)
        ev = read_evaluation(path)
        if ev is None:
            return None
        if not self.policy.is_file():
            raise ValueError(f"{self.dir}: {path.name} has no policy file "
                             f"({self.policy.name}) to belong to; train the run again")
        if ev.get("settings", {}).get("policy_sha256") != file_sha256(self.policy):
            raise ValueError(f"{path}: an evaluation of another policy file "
                             f"than {self.policy} (its sha256 differs); evaluate it again "
                             f"(`socialdrive evaluate --run {self.dir} --method "
                             f"'{self.method}'`)")
        return ev

    def retrain_comparison(self, backend: str) -> dict[str, Any] | None:
        """When the run was trained again, its evaluation before (`RunFiles.before_retrain_file`)
        and now, under the same settings (the policy files differ or not); None otherwise."""
        old = read_evaluation(self.files.before_retrain_file(backend))
        new = read_evaluation(self.files.eval_file(backend))
        if old is None or new is None or _settings_only(old) != _settings_only(new):
            return None
        before = {k: old["summary"][k] for k in RETRAIN_KEYS}
        after = {k: new["summary"][k] for k in RETRAIN_KEYS}
        return {"method": self.method, "seed": self.seed, "identical": before == after,
                "before": before, "after": after}


def _settings_only(evaluation: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in evaluation.get("settings", {}).items() if k != "policy_sha256"}


def find_runs(runs_dir: str | Path) -> dict[str, list[int]]:
    """The (method, seeds) of the run folders under `runs_dir` (each method by its run.json,
    which must name its folder), in the order found; ValueError naming a manifest that does
    not."""
    found: dict[str, list[int]] = {}
    for manifest in run_manifests(runs_dir):
        try:
            method = json.loads(manifest.read_text()).get("method")
        except (ValueError, AttributeError) as exc:
            raise ValueError(f"{manifest}: not a run's JSON object ({exc})") from exc
        seed = int(manifest.parent.name.removeprefix("seed"))
        if not isinstance(method, str) or method_slug(method) != manifest.parent.parent.name:
            raise ValueError(f"{manifest}: method {method!r} does not name its folder")
        found.setdefault(method, []).append(seed)
    return found


def methods_of_seed(out: str | Path, seed: int) -> list[str]:
    """The methods of the runs of `seed` under `out`, by their run.json (the folder's name
    where it does not say)."""
    methods = []
    for manifest in run_manifests(out, seed):
        try:
            methods.append(str(json.loads(manifest.read_text()).get("method")))
        except (ValueError, OSError, AttributeError):
            methods.append(manifest.parent.parent.name)
    return methods
