"""The endpoints beyond Table II's, for every learner's seed and every scripted policy on the
evaluation set, and H4 (docs/studies/us101.md).

Each run's policy is played again on its folder's evaluation set (`evaluate.evaluate_policy`:
the same episodes as its eval_batch.json, whose success and collision rates it must give again
exactly, else it is refused), now with each episode's time to the lane change and courtesy
measure (the VOI study's definitions); the scripted reference policies of the VOI study
(`voi.value.batch_policy`: the gap rules, the estimates, the look-ahead planners) are played on
the same episodes. Per learner: the mean over seeds with a Student-t 95 % interval
(`evaluate.pool_seeds`); per scripted policy: Wilson intervals for the rates, bootstrap for
the means (`evaluate.summarise`). Cached: `endpoints_batch.json` beside each run (keyed as its
evaluation: the policy file's sha256 and the settings), `scripted/<policy>.json` in the
results folder (keyed by the settings and the planners' settings).

H4: the gap `planner-blind`'s success - the best learner's mean success (the method with the
highest mean over its seeds), in points, with a normal 95 % interval from the learner's
standard error over seeds and the planner's binomial one over its episodes, in quadrature.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from socialdrive.atomic import atomic_write_files, atomic_write_text
from socialdrive.intervals import Z95
from socialdrive.provenance import git_revision
from socialdrive.runs.evaluate import (
    ENDPOINT_MEANS,
    EVAL_SEED,
    EvalSettings,
    endpoint_summary,
    evaluate_policy,
    pool_seeds,
)
from socialdrive.runs.folder import file_sha256
from socialdrive.runs.run import Run, eval_key

#: the blind planner H4 measures the learners against
PLANNER = "planner-blind"
#: the rates of the table, in its order
RATES = ("success_rate", "collision_rate", "neither_rate")


def run_endpoints(run: Run, ev: EvalSettings, model: str | None = None,
                  progress: bool = False) -> dict[str, float]:
    """The run's `endpoint_summary` on the evaluation set `ev` (cached beside the run). Its
    rates must equal its evaluation's (eval_<backend>.json): ValueError naming the run if not.
    The policy is loaded and observes as its trainer says (`trainers.trainer_of`: SB3's model
    on the DQN's observation, as its evaluation played it, with no intention model)."""
    from socialdrive.runs.trainers import trainer_of

    trainer = trainer_of(run.method)
    if trainer.check:
        model = None
    path = run.dir / f"endpoints_{ev.backend}.json"
    key = eval_key(ev, model, file_sha256(run.policy))
    if path.is_file():
        cached = json.loads(path.read_text())
        if cached.get("settings") == key:
            return cached["summary"]
    evaluation = run.evaluation(ev, model)
    if evaluation is None:
        raise ValueError(f"{run.dir}: no evaluation with these settings to check the endpoints "
                         f"against; run reproduce (or evaluate --run) first")
    rows = evaluate_policy(trainer.load_policy(run.policy), trainer.obs_method, ev.episodes,
                           ev.num_envs, ev.backend, ev.env_config, model, ev.seed, progress)
    summary = endpoint_summary(rows)
    for rate in RATES:
        if summary[rate] != evaluation["summary"][rate]:
            raise ValueError(f"{run.dir}: the endpoints' {rate} {summary[rate]} is not its "
                             f"evaluation's {evaluation['summary'][rate]}: not the same episodes")
    atomic_write_text(path, json.dumps({"method": run.method, "settings": key,
                                        "summary": summary, "revision": git_revision()},
                                       indent=1, sort_keys=True) + "\n")
    return summary


def h4_gap(planner: Mapping[str, float], learners: Mapping[str, Sequence[float]]
           ) -> dict[str, Any]:
    """H4: `planner`'s success rate (its summary) minus the best learner's mean (learners:
    method -> per-seed success rates), with the normal interval of the two standard errors in
    quadrature (the learner's over seeds, the planner's binomial over its episodes)."""
    best = max(learners, key=lambda m: float(np.mean(learners[m])))
    x = np.asarray(learners[best], dtype=float)
    se_l = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else 0.0
    p, n = float(planner["success_rate"]), int(planner["episodes"])
    se_p = math.sqrt(p * (1 - p) / n)
    gap = p - float(x.mean())
    half = Z95 * math.hypot(se_l, se_p)
    return {"best": best, "seeds": int(x.size), "gap": gap, "lo": gap - half, "hi": gap + half,
            "planner": p, "learner": float(x.mean()), "closed": gap - half <= 0}


def endpoints_table(per_method: Mapping[str, Sequence[Mapping[str, float]]],
                    scripted: Mapping[str, Mapping[str, float]], header: str = ""
                    ) -> tuple[str, str]:
    """endpoints.md and endpoints.csv: a row per learner (the mean over its seeds, Student-t
    95 %) and per scripted policy (its episodes), then H4."""
    keys = [*RATES, *(k for k, _, _ in ENDPOINT_MEANS)]
    rows = [(m, len(seeds), pool_seeds(list(seeds), keys)) for m, seeds in per_method.items()]
    rows += [(name, 0, s) for name, s in scripted.items()]
    labels = ["success %", "collision %", "missed merge %", *(lab for _, _, lab in ENDPOINT_MEANS)]
    md = ["# The endpoints on the evaluation set (docs/studies/us101.md)", ""]
    if header:
        md += [header, ""]
    md += ["Learners: the mean over seeds (Student-t 95 % over seeds); scripted policies: their "
           "episodes (Wilson 95 % for rates, bootstrap for means). Time to merge and courtesy "
           "over the episodes with a lane change.", "",
           "| policy | seeds | " + " | ".join(labels) + " |",
           "| --- | --- | " + " | ".join("---" for _ in labels) + " |"]
    csv_lines = ["policy,seeds," + ",".join(f"{k},{k}_lo,{k}_hi" for k in keys)]
    for name, n_seeds, s in rows:
        cells = []
        for k in keys:
            scale = 100.0 if k in RATES else 1.0
            cells.append(f"{scale * s[k]:.2f} [{scale * s[f'{k}_lo']:.2f}, "
                         f"{scale * s[f'{k}_hi']:.2f}]")
        md.append(f"| {name} | {n_seeds or 'scripted'} | " + " | ".join(cells) + " |")
        csv_lines.append(f"{name},{n_seeds}," + ",".join(
            f"{s[k]!r},{s[f'{k}_lo']!r},{s[f'{k}_hi']!r}" for k in keys))
    if PLANNER in scripted and per_method:
        h = h4_gap(scripted[PLANNER], {m: [float(x["success_rate"]) for x in seeds]
                                       for m, seeds in per_method.items()})
        md += ["", f"**H4** (the gap to close): {PLANNER} {100 * h['planner']:.2f} % success - "
               f"the best learner, {h['best']} ({h['seeds']} seeds), {100 * h['learner']:.2f} % "
               f"= {100 * h['gap']:+.2f} [{100 * h['lo']:+.2f}, {100 * h['hi']:+.2f}] points "
               f"(normal 95 %: the seeds' and the planner's standard errors in quadrature): "
               f"{'closed' if h['closed'] else 'open'}."]
        csv_lines.append(f"H4 {h['best']},{h['seeds']},{h['gap']!r},{h['lo']!r},{h['hi']!r}"
                         + "," * (3 * len(keys) - 3))
    return "\n".join(md) + "\n", "\n".join(csv_lines) + "\n"


#: the scripted policies' markers on the right panel (hollow, orange; cycled past nine)
SCRIPTED_MARKERS = ("D", "s", "^", "v", "o", "P", "X", "*", "h")


def draw_endpoints(axes, per_method: Mapping[str, Sequence[Mapping[str, float]]],
                   scripted: Mapping[str, Mapping[str, float]]) -> None:
    """The learners against the scripted policies on two matplotlib axes. Left: success % per
    policy, each learner's seed a dot (blue) with the mean over seeds and its Student-t 95 %
    (black), each scripted policy its rate with its Wilson 95 % (orange). Right: success %
    against the mean time to merge, a dot per learner's seed (a colour per method) and a
    labelled diamond per scripted policy."""
    left, right = axes
    rng = np.random.default_rng(0)  # jitter only
    names = [*per_method, *scripted]
    for x, name in enumerate(names):
        if name in per_method:
            seeds = per_method[name]
            y = 100 * np.array([float(s["success_rate"]) for s in seeds])
            left.plot(x + rng.uniform(-0.18, 0.18, y.size), y, "o", ms=3.5, alpha=0.6,
                      color="tab:blue")
            q = pool_seeds(list(seeds), ("success_rate",))
            color, gid = "k", f"learner:{name}"
        else:
            q, color, gid = scripted[name], "tab:orange", f"scripted:{name}"
        left.errorbar([x + 0.3], [100 * q["success_rate"]], gid=gid,
                      yerr=[[100 * (q["success_rate"] - q["success_rate_lo"])],
                            [100 * (q["success_rate_hi"] - q["success_rate"])]],
                      fmt="_" if name in per_method else "D", ms=10 if name in per_method else 5,
                      color=color, capsize=3, lw=1.2)
    left.set_xticks(range(len(names)))
    left.set_xticklabels(names, rotation=60, ha="right", fontsize=8)
    left.set_ylabel("success % (evaluation set)")
    left.set_title("learners (blue: a seed; black: mean, t 95 %) and scripted (orange, Wilson)",
                   fontsize=9)
    left.grid(alpha=0.3, axis="y")
    learners, marks = [], []  # each legend's handles
    for name, seeds in per_method.items():
        learners += right.plot([float(s["time_to_merge"]) for s in seeds],
                               [100 * float(s["success_rate"]) for s in seeds], "o", ms=4,
                               alpha=0.7, label=f"{name} ({len(seeds)} seeds)",
                               gid=f"learner:{name}")
    # the scripted policies sit close together (the planners at one point): a hollow marker
    for i, (name, q) in enumerate(scripted.items()):  # each, named in a legend
        marks += right.plot([float(q["time_to_merge"])], [100 * float(q["success_rate"])],
                            SCRIPTED_MARKERS[i % len(SCRIPTED_MARKERS)], ms=7, mew=1.3,
                            mfc="none", color="tab:orange", label=name, gid=f"scripted:{name}")
    right.set_xlabel("mean time to merge, s (episodes with a lane change)")
    right.set_ylabel("success %")
    right.set_title("success against time to merge: a dot = a learner's seed", fontsize=9)
    right.grid(alpha=0.3)
    if learners:
        right.add_artist(right.legend(handles=learners, fontsize=7, loc="upper left",
                                      bbox_to_anchor=(1.01, 1.0), title="learners",
                                      title_fontsize=7))
    if marks:  # the learners' legend beside the axes, the scripted one in the empty bottom
        right.legend(handles=marks, fontsize=7, loc="lower left", ncol=3, title="scripted",
                     title_fontsize=7)


def endpoints_png(per_method: Mapping[str, Sequence[Mapping[str, float]]],
                  scripted: Mapping[str, Mapping[str, float]]) -> bytes:
    """`draw_endpoints` as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from socialdrive.studies.learners.curves import figure_png

    fig, axes = plt.subplots(1, 2, figsize=(15, 5), gridspec_kw={"width_ratios": [1.1, 1]})
    try:
        draw_endpoints(axes, per_method, scripted)
        fig.suptitle("The learners against the scripted policies, on the same evaluation episodes",
                     fontsize=10)
        fig.tight_layout(rect=(0, 0, 0.87, 1))  # room on the right for the learners' legend
        return figure_png(fig, dpi=110)
    finally:
        plt.close(fig)


def write_endpoints(results_dir: str | Path, runs: Mapping[str, Sequence[int]],
                    ev: EvalSettings, model: str | None = None,
                    scripted: Mapping[str, Mapping[str, float]] | None = None,
                    header: str = "", log=print) -> list[Path]:
    """Every run's endpoints (`run_endpoints`) and the scripted policies' (their summaries,
    `scripted`: the VOI study plays them, `voi.value.scripted_endpoints`) into
    `results_dir/endpoints.md`, `.csv` and `.png` (`endpoints_png`)."""
    from socialdrive.runs.trainers import open_run

    folder = Path(results_dir)
    per_method: dict[str, list[dict[str, float]]] = {}
    for method, seeds in runs.items():
        for k in seeds:
            per_method.setdefault(method, []).append(
                run_endpoints(open_run(folder / "runs", method, k), ev, model))
        log(f"  {method}: {len(seeds)} seeds")
    md, csv = endpoints_table(per_method, dict(scripted or {}), header)
    out = [folder / "endpoints.md", folder / "endpoints.csv", folder / "endpoints.png"]
    atomic_write_files(dict(zip(out, (md, csv, endpoints_png(per_method, dict(scripted or {}))),
                                strict=True)))
    return out


def folder_settings(results_dir: str | Path) -> tuple[EvalSettings, str | None,
                                                      dict[str, list[int]]]:
    """A results folder of `reproduce`: its evaluation settings and model (protocol.json) and
    its runs evaluated with them (method -> seeds)."""
    from socialdrive.runs.folder import ResultsFiles
    from socialdrive.runs.run import find_runs
    from socialdrive.runs.trainers import open_run

    files = ResultsFiles(results_dir)
    if not files.protocol.is_file():
        raise ValueError(f"{files.dir}: no protocol.json (a folder `reproduce --out` wrote)")
    settings = json.loads(files.protocol.read_text()).get("settings") or {}
    try:
        ev = EvalSettings(int(settings["eval_episodes"]), int(settings["eval_num_envs"]),
                          "batch", env_config=dict(settings.get("env_config") or {}))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{files.protocol}: no evaluation settings ({exc})") from None
    model = settings.get("model")
    runs = {m: sorted(k for k in seeds if open_run(files.runs, m, k).evaluation(ev, model))
            for m, seeds in find_runs(files.runs).items()}
    runs = {m: k for m, k in runs.items() if k}
    if not runs:
        raise ValueError(f"{files.runs}: no run evaluated with the folder's settings yet")
    return ev, model, runs


__all__ = ["EVAL_SEED", "draw_endpoints", "endpoints_png", "endpoints_table", "folder_settings", "h4_gap", "run_endpoints",
           "write_endpoints"]
