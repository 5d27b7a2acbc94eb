"""Table II: our numbers per (method, seed) and pooled over seeds, beside the paper's.

`render_tables` renders `table2.csv`, `table2.md` (with the comparisons and the by-intention
sections) and, when ablation runs are given, `ablations.csv`/`.md`, reading only the run
folders (their evaluations, run.json and before-retrain records): no training, no evaluation.
`socialdrive reproduce` and `socialdrive table` both write their tables through it, and with
them `hypotheses.md`/`.csv` (H1-H3, `hypotheses.py`) when DQN, DQN-YI and DQN-oracle have two
seeds or more.

The tables are one set (`ResultsFiles.tables`), rendered from one read of the runs
and written together or not at all (`Tables.write`, `atomic.atomic_write_files`); a file of the set the new state does not
produce is removed. Before writing, `check_rerun` compares the new rows with those the folder's
earlier outputs hold: a rerun that would drop rows (fewer seeds, fewer methods), the hypotheses
or runs protocol.json declares is refused, saying what it would drop, unless `--force`.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from socialdrive.agents.methods import ABLATIONS, EXTENSIONS, PAPER_METHODS
from socialdrive.atomic import atomic_write_files, atomic_write_text
from socialdrive.intervals import mean_rate_difference
from socialdrive.provenance import command_line, git_revision
from socialdrive.runs.evaluate import METRICS, pool_seeds
from socialdrive.runs.folder import ResultsFiles, RunFiles
from socialdrive.runs.run import find_runs
from socialdrive.runs.trainers import check_methods, is_check, open_run, trainer_of
from socialdrive.studies.learners.comparisons import render_by_intention, render_differences
from socialdrive.studies.learners.hypotheses import (
    MIN_SEEDS,
    analysable,
    design_for,
    hypotheses_texts,
)
from socialdrive.studies.learners.protocols import recorded_preregistered

#: the paper's Table II (5000 test episodes, one run, no intervals): collision %, success %,
#: average reward, average speed (m/s)
PAPER_TABLE_II: dict[str, tuple[float, float, float, float]] = {
    "A2C": (20.98, 78.16, 6.69, 25.82),
    "DQN": (16.74, 83.10, 7.87, 26.58),
    "D3QN": (16.22, 83.34, 8.21, 26.41),
    "Double DQN": (15.96, 83.82, 8.65, 24.91),
    "Dueling DQN": (14.84, 84.76, 8.83, 26.92),
    "DQN-YI": (7.52, 92.02, 10.63, 26.20),
}

COLUMNS = ["method", "seed", "episodes"] + [
    c for m in METRICS for c in (m, f"{m}_lo", f"{m}_hi")]


def table_rows(per_run: Mapping[str, Mapping[int, Mapping[str, float]]]) -> list[dict[str, Any]]:
    """One row per (method, seed) and one pooled row per method (seed `all`)."""
    rows: list[dict[str, Any]] = []
    for method, seeds in per_run.items():
        for seed in sorted(seeds):
            rows.append({"method": method, "seed": seed, **_pick(seeds[seed])})
        rows.append({"method": method, "seed": "all",
                     **_pick(pool_seeds([seeds[k] for k in sorted(seeds)]))})
    return rows


def _pick(summary: Mapping[str, float]) -> dict[str, Any]:
    return {c: summary[c] for c in COLUMNS[2:]}


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def write_csv(path: str | Path, rows: Sequence[dict[str, Any]]) -> Path:
    return atomic_write_text(path, csv_text(rows))


def _pct(r: Mapping[str, Any], m: str) -> str:
    return f"{100 * r[m]:.2f} [{100 * r[m + '_lo']:.2f}, {100 * r[m + '_hi']:.2f}]"


def _num(r: Mapping[str, Any], m: str) -> str:
    return f"{r[m]:.2f} [{r[m + '_lo']:.2f}, {r[m + '_hi']:.2f}]"


def render_markdown(rows: Sequence[dict[str, Any]], header: str, notes: Sequence[str] = (),
                    sections: Sequence[Sequence[str]] = ()) -> str:
    """The table (pooled rows beside the paper's), the per-seed rows, then each of `sections`
    (markdown lines) and the notes."""
    pooled = [r for r in rows if r["seed"] == "all"]
    seeds = {r["method"]: sum(1 for x in rows if x["method"] == r["method"] and x["seed"] != "all")
             for r in pooled}
    lines = [header.rstrip(), "",
             "Ours: pooled over training seeds, mean with a 95 % Student-t interval across seeds "
             "(one seed: Wilson for rates, bootstrap for means, over its episodes). "
             "Paper: Table II as printed (one run, no intervals).", "",
             "| method | seeds | episodes | collision % (ours) | paper | success % (ours) | "
             "paper | neither % (ours) | avg reward (ours) | paper | avg speed m/s (ours) | "
             "paper |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in pooled:
        p = PAPER_TABLE_II.get(r["method"])
        pc = [f"{v:.2f}" for v in p] if p else ["", "", "", ""]
        lines.append(f"| {r['method']} | {seeds[r['method']]} | {int(r['episodes'])} | "
                     f"{_pct(r, 'collision_rate')} | {pc[0]} | {_pct(r, 'success_rate')} | "
                     f"{pc[1]} | {_pct(r, 'neither_rate')} | {_num(r, 'avg_reward')} | {pc[2]} | "
                     f"{_num(r, 'avg_speed')} | {pc[3]} |")
    lines += ["", "Per seed:", "",
              "| method | seed | collision % | success % | neither % | avg reward | avg speed |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r["seed"] == "all":
            continue
        lines.append(f"| {r['method']} | {r['seed']} | {_pct(r, 'collision_rate')} | "
                     f"{_pct(r, 'success_rate')} | {_pct(r, 'neither_rate')} | "
                     f"{_num(r, 'avg_reward')} | {_num(r, 'avg_speed')} |")
    for sec in sections:
        if sec:
            lines += [""] + list(sec)
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


HIGHWAY = "highway"
REWARD_NOTE = ("Average reward is the episode return of eq. (20) unnormalised (up to 3 per policy "
               "step, docs/scenario.md 'Reward'); the paper's 6.7-10.6 imply a scaling or episode "
               "length it does not state, so compare rewards within our columns only.")
ABLATION_NOTE = ("DQN-history: the last 4 policy steps (2 s) of Kinematics observations; "
                 "DQN-oracle: the TV's true intention appended; DQN-YI-ngsim: P(yield) from "
                 "the NGSIM-fit model instead of the simulator-fit one.")


#: what the summed training wall time is (the tables' headers say it after the number)
WALL_NOTE = ("each run's, all sessions, from its run.json; the seeds the batched trainer "
             "trains together each record the group's wall time, so a group counts once per seed")


def training_wall_s(runs_dir: Path, runs: Mapping[str, Sequence[int]]) -> float:
    """Training wall time summed over our runs (the checks' left out) and their sessions
    (resumes included), from run.json (`WALL_NOTE`: a batched group counts once per seed)."""
    return sum(open_run(runs_dir, m, k).training_wall_s
               for m, seeds in runs.items() if not is_check(m) for k in seeds)


def method_order() -> list[str]:
    """Every method a results folder can hold, in the tables' order: the paper's methods, the
    ablations, the extensions, the checks (SB3's DQN)."""
    return [m.name for m in PAPER_METHODS + ABLATIONS + EXTENSIONS] + list(check_methods())


def runs_on_disk(runs_dir: Path) -> dict[str, list[int]]:
    """The (method, seeds) of the run folders under `runs_dir`, in the protocol's order: the
    paper's methods, the ablations, the checks (each method by its run.json: `run.find_runs`)."""
    found = find_runs(runs_dir)
    order = method_order()
    unknown = sorted(set(found) - set(order))
    if unknown:
        raise ValueError(f"{runs_dir}: runs of unknown methods {unknown}")
    if not found:
        raise ValueError(f"{runs_dir}: no run folders (<method>/seed<k>/run.json)")
    return {m: sorted(found[m]) for m in order if m in found}


@dataclass
class Tables:
    """A results folder's tables, rendered from one read of its runs, not written yet."""

    files: dict[Path, str]  # the files of the set this state produces, and their texts
    remove: list[Path]  # the files of the set it does not produce (an earlier state's)
    notes: list[str]  # the highway-env check notes

    def write(self) -> list[Path]:
        """Write the set or none of it; remove the files of the set it does not hold."""
        return atomic_write_files(self.files, [p for p in self.remove if p.exists()])


def render_tables(results_dir: str | Path, runs: Mapping[str, Sequence[int]],
                  ablations: Sequence[str], title: str, header: str, backend: str = "batch",
                  highway_check: bool = True, runs_dir: str | Path | None = None,
                  preregistered: bool = False, check_progress: bool = False) -> Tables:
    """Table II (and the ablations when `ablations` names runs) and H1-H3 from the run folders,
    each read once: `runs` maps each method to its seeds (SB3's DQN included), `ablations` the
    methods kept out of Table II for ablations.*. `header` (markdown lines below the title) says
    how the tables were made. Every run needs its evaluation on `backend` (ValueError naming
    the run). The notes: the highway-env check's (each method's best and worst seed, when their
    highway-env evaluations are on disk). The runs are read from `runs_dir` (default:
    `results_dir/runs`); `preregistered`: they are a pre-registered protocol's (hypotheses.md
    says so, or that it is exploratory); `check_progress`: the header says "partial" while
    some of the highway-env check's evaluations are not on disk (a folder whose check was run
    or started)."""
    out = ResultsFiles(results_dir)
    if runs_dir is not None:
        out.runs = Path(runs_dir)
    per_run: dict[str, dict[int, dict[str, float]]] = {}
    per_intent: dict[str, dict[int, dict[str, Any]]] = {}
    eval_settings: dict[str, Any] = {}
    for method, seeds in runs.items():
        per_run[method] = {}
        for seed in seeds:
            run = open_run(out.runs, method, seed)
            ev = run.current_evaluation(backend)
            if ev is None:
                raise ValueError(f"{run.dir}: no evaluation "
                                 f"({run.files.eval_file(backend).name}); "
                                 f"evaluate the run first (`socialdrive evaluate --run ...`)")
            per_run[method][seed] = ev["summary"]
            if ev.get("by_intention"):
                per_intent.setdefault(method, {})[seed] = ev["by_intention"]
            eval_settings = {k: v for k, v in ev["settings"].items() if k != "policy_sha256"}
    ours = [open_run(out.runs, m, k) for m, seeds in runs.items() if not is_check(m)
            for k in seeds]
    train_episodes = sorted({run.train_episodes for run in ours} - {None})
    notes = [f"{'/'.join(map(str, train_episodes))} training episodes per run, "
             f"{eval_settings.get('episodes')} greedy evaluation "
             f"episodes per run on the {backend} backend, evaluation seeds disjoint from "
             f"training seeds (docs/runs.md, 'Metrics and intervals').", REWARD_NOTE]
    for method, seeds in runs.items():
        trainer = trainer_of(method)
        note = trainer.table_note(trainer.run(out.runs, seeds[0])) if trainer.check else None
        if note is not None:
            notes.append(note)
    table_methods = [m for m in runs if m not in ablations]
    highway_notes = []
    if highway_check and backend != HIGHWAY:
        checked = {m: per_run[m] for m in table_methods if not is_check(m)}
        picks = highway_picks(checked)
        highway_notes = _highway_notes(highway_checks(out.runs, picks, backend), backend)
        if check_progress and len(highway_notes) < len(picks):
            header += (f"  \n**partial: highway-env check {len(highway_notes)} of {len(picks)} "
                       f"evaluations**")
    notes += highway_notes
    rows = table_rows({m: per_run[m] for m in table_methods})
    files: dict[Path, str] = {out.table2_csv: csv_text(rows)}
    if ablations:
        keep = [m for m in ("DQN", "DQN-YI") if m in per_run] + sorted(ablations)
        ab_rows = table_rows({m: per_run[m] for m in keep})
        files[out.ablations_csv] = csv_text(ab_rows)
        files[out.ablations_md] = render_markdown(
            ab_rows, f"# Ablations\n\n{header}", sections=[
                render_differences({m: per_run[m] for m in keep}),
                render_by_intention({m: per_intent[m] for m in keep if m in per_intent})],
            notes=notes + [ABLATION_NOTE])
    retrains = sorted((c for run in ours if (c := run.retrain_comparison(backend))),
                      key=lambda c: (c["method"], c["seed"]))
    if retrains:
        notes.append(retrain_summary(retrains, backend))
    files[out.table2_md] = render_markdown(
        rows, f"# {title}\n\n{header}", notes, sections=[
        render_differences({m: per_run[m] for m in table_methods}),
        render_by_intention({m: per_intent[m] for m in table_methods if m in per_intent})])
    hypotheses = hypotheses_texts(per_run, header, preregistered)
    if hypotheses is not None:
        files[out.hypotheses_csv], files[out.hypotheses_md] = hypotheses
    return Tables(files, [p for p in out.tables() if p not in files], highway_notes)


def held_rows(results_dir: str | Path) -> dict[Path, list[tuple[str, int]]]:
    """The (method, seed) rows (not the pooled ones) of the folder's table2.csv and
    ablations.csv, by file; ValueError naming a file that is not a Table II CSV."""
    out = ResultsFiles(results_dir)
    held: dict[Path, list[tuple[str, int]]] = {}
    for path in (out.table2_csv, out.ablations_csv):
        if not path.is_file():
            continue
        try:
            with path.open(newline="") as f:
                rows = list(csv.DictReader(f))
            held[path] = [(r["method"], int(r["seed"])) for r in rows if r["seed"] != "all"]
        except (KeyError, TypeError, ValueError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not a Table II CSV ({exc}); give --force to replace it, "
                             f"or another --out") from None
    return held


def check_rerun(results_dir: str | Path, rows: Mapping[str, Iterable[int]], force: bool = False,
                declared: Mapping[str, int] | None = None) -> list[str]:
    """What the folder's earlier outputs hold that new outputs of `rows` (method -> the seeds
    its tables would hold) would drop: rows of table2.csv/ablations.csv, hypotheses.md/.csv, and
    (with `declared`, the new protocol's seed count per method) the runs protocol.json declares.
    ValueError saying so unless `force`; returns the list (empty: nothing is dropped)."""
    out = ResultsFiles(results_dir)
    keep = {(m, k) for m, seeds in rows.items() for k in seeds}
    dropped: list[str] = []
    try:
        held = held_rows(out.dir)
    except ValueError:
        if not force:
            raise
        held = {}
    listed: set[tuple[str, int]] = set()
    for path, pairs in held.items():
        gone = [pair for pair in pairs if pair not in keep and pair not in listed]
        listed.update(gone)
        if gone:
            dropped.append(f"{path.name} rows {_seed_list(gone)}")
    if (out.hypotheses_csv.is_file() or out.hypotheses_md.is_file()) and not analysable(
            {m: list(seeds) for m, seeds in rows.items()}):
        design = design_for(rows)
        dropped.append(f"{out.hypotheses_md.name}/.csv ({design.title} need "
                       f"{', '.join(design.methods)} with {MIN_SEEDS} seeds or more each)")
    before = _declared(out) if declared is not None else None
    if before is not None and declared is not None:
        gone = [(m, k) for m, n in before.items() for k in range(n) if k >= declared.get(m, 0)]
        if gone:
            counts = ", ".join(f"{m} x {n} there, " + (f"x {declared[m]}" if m in declared
                                                       else "none") + " here"
                               for m, n in before.items() if declared.get(m, 0) < n)
            dropped.append(f"{out.protocol.name} runs {_seed_list(gone)} ({counts})")
    if dropped and not force:
        raise ValueError(f"--out {out.dir} holds results this rerun would drop: "
                         f"{'; '.join(dropped)}; give --force to write the new outputs without "
                         f"them (the run folders stay on disk), or another --out")
    return dropped


def _declared(out: ResultsFiles) -> dict[str, int] | None:
    """The runs protocol.json declares (method -> seed count), when it says (`reproduce`)."""
    try:
        counts = json.loads(out.protocol.read_text())["settings"]["seeds_per_method"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not isinstance(counts, dict) or not all(
            isinstance(n, int) and not isinstance(n, bool) for n in counts.values()):
        return None
    return counts


def _seed_list(pairs: Iterable[tuple[str, int]]) -> str:
    """[("DQN", 1), ("DQN", 2), ("DQN", 3), ("A2C", 0)] -> "DQN seeds 1-3, A2C seed 0"."""
    by: dict[str, list[int]] = {}
    for m, k in pairs:
        by.setdefault(m, []).append(k)
    parts = []
    for m, seeds in by.items():
        seeds = sorted(set(seeds))
        spans, lo = [], seeds[0]
        for a, b in zip(seeds, seeds[1:] + [None], strict=True):
            if b != a + 1:
                spans.append(f"{lo}" if lo == a else f"{lo}-{a}")
                lo = b
        parts.append(f"{m} seed{'s' * (len(seeds) > 1)} {', '.join(spans)}")
    return ", ".join(parts)


def highway_picks(per_run: Mapping[str, Mapping[int, Mapping[str, float]]]
                  ) -> list[tuple[str, int]]:
    """Each method's worst and best seed by success rate (the highway-env check's runs)."""
    picks = []
    for method, seeds in per_run.items():
        ranked = sorted(seeds, key=lambda k: seeds[k]["success_rate"])
        picks += [(method, seed) for seed in sorted({ranked[0], ranked[-1]})]
    return picks


def highway_checks(runs_dir: str | Path, picks: Iterable[tuple[str, int]],
                   backend: str = "batch") -> list[dict[str, Any]]:
    """The highway-env evaluations on disk of the runs `picks` names ((method, seed) each; the
    check's are `highway_picks`), in that order: each one's highway-env summary and episodes
    beside its `backend` evaluation's ("other", "n_other"; the run needs one)."""
    checks = []
    for method, seed in picks:
        run = open_run(runs_dir, method, seed)
        ev = run.current_evaluation(HIGHWAY)
        if ev is None:
            continue
        m = run.current_evaluation(backend)
        if m is None:
            raise ValueError(f"{run.dir}: a highway-env evaluation but none on {backend} "
                             f"({run.files.eval_file(backend).name}) to set it beside")
        checks.append({"method": method, "seed": seed, "highway": ev["summary"],
                       "other": m["summary"], "n": ev.get("settings", {}).get("episodes"),
                       "n_other": m.get("settings", {}).get("episodes")})
    return checks


def overlaps(check: Mapping[str, Any]) -> bool:
    """Whether both backends' intervals overlap on collision and on success."""
    return all(_overlap(check["other"], check["highway"], m)
               for m in ("collision_rate", "success_rate"))


def pooled_check(checks: Sequence[Mapping[str, Any]]
                 ) -> dict[str, tuple[float, float, float, int]] | None:
    """The check's evaluations taken together (two or more, each with its episode counts): per
    rate ("success_rate", "collision_rate") the mean over the checked runs of highway-env's rate
    minus the other backend's, its 95 % interval (`intervals.mean_rate_difference`) and in how
    many runs highway-env's is the higher. Each run's own intervals are wide for a shift of a
    point; pooled, the runs say whether the backends differ by that much on the whole.
    Exploratory: no protocol registers it. None for fewer than two."""
    if len(checks) < 2 or any(not c["n"] or not c["n_other"] for c in checks):
        return None
    out = {}
    for name in ("success_rate", "collision_rate"):
        pairs = [(c["highway"][name], c["n"], c["other"][name], c["n_other"]) for c in checks]
        out[name] = (*mean_rate_difference(pairs), sum(a > b for a, _, b, _ in pairs))
    return out


def _highway_notes(checks: Sequence[Mapping[str, Any]], backend: str) -> list[str]:
    notes = []
    for c in checks:
        r, b, n = c["highway"], c["other"], c["n"]
        # (the count when the check is sized apart from the evaluation: `reproduce.check_episodes`)
        notes.append(f"highway-env check, {c['method']} seed {c['seed']}"
                     + (f" ({n} episodes)" if n and n != c["n_other"] else "") + ": collision "
                     f"{r['collision_rate']:.2%} vs {b['collision_rate']:.2%} ({backend}), "
                     f"success {r['success_rate']:.2%} vs {b['success_rate']:.2%}: "
                     f"{'intervals overlap' if overlaps(c) else 'INTERVALS DO NOT OVERLAP'}")
    return notes


def _overlap(a: Mapping[str, float], b: Mapping[str, float], m: str) -> bool:
    return a[f"{m}_lo"] <= b[f"{m}_hi"] and b[f"{m}_lo"] <= a[f"{m}_hi"]


def retrain_summary(checks: list[dict[str, Any]], backend: str = "batch") -> str:
    """One note on the runs trained again because their policy file was not kept: the table
    holds the new evaluations; the old ones show how far a retrain moves a result."""
    same = sum(c["identical"] for c in checks)
    parts = [f"{c['method']} {c['seed']}: {100 * c['before']['collision_rate']:.1f} -> "
             f"{100 * c['after']['collision_rate']:.1f}" for c in checks]
    record = RunFiles(".", "x", 0).before_retrain_file(backend).name
    return (f"{len(checks)} runs were trained again from their seed because their policy files "
            f"had not been kept (a new machine); {same} came out identical. The table holds the "
            f"new evaluations (of the committed policies); the old ones are kept as "
            f"`{record}`. Collision % before -> after: " + "; ".join(parts) + ".")


def _table_order(protocol: dict[str, Any] | None, runs: dict[str, list[int]]
                 ) -> tuple[dict[str, list[int]], list[str]]:
    """The runs in the order `reproduce` wrote them and the methods kept out of Table II: those
    the results folder's `protocol.json` (`protocol`, None without one) does not list among its
    table's methods (`--protocol` puts DQN-oracle and DQN-history in the table); without a
    list, the ablations."""
    settings = (protocol or {}).get("settings")
    listed = settings.get("methods") if isinstance(settings, dict) else None
    if not isinstance(listed, list):
        return runs, [m.name for m in ABLATIONS + EXTENSIONS if m.name in runs]
    first = [m for m in listed if m in runs]
    order = first + [m for m in runs if m not in first and not is_check(m)] + [
        m for m in check_methods() if m in runs]
    return {m: runs[m] for m in order}, [m for m in order if m not in first and not is_check(m)]


def read_protocol(results_dir: str | Path) -> tuple[dict[str, Any] | None, Path]:
    """The results folder's protocol.json (None without one, or when it is not an object) and
    its path; ValueError naming the file when it is not JSON."""
    path = ResultsFiles(results_dir).protocol
    if not path.is_file():
        return None, path
    try:
        protocol = json.loads(path.read_text())
    except ValueError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    return (protocol if isinstance(protocol, dict) else None), path


def _check_started(protocol: dict[str, Any] | None) -> bool:
    """Whether protocol.json records a highway-env check (its progress has `highway_check`:
    `reproduce` ran or started it), so the tables say while it is partial."""
    progress = (protocol or {}).get("progress")
    return isinstance(progress, dict) and "highway_check" in progress


def write_run_tables(results_dir: str | Path, out: str | Path, backend: str = "batch",
                     force: bool = False, log=lambda _: None) -> list[str]:
    """`socialdrive table`: the tables of every run folder under `results_dir/runs` into `out`
    (the ablations when ablation runs are there); returns the highway-env check notes. Holds
    `out`'s results-folder lock; refuses (unless `force`) when the new tables would drop rows
    or hypotheses `out` holds (`check_rerun`)."""
    runs_dir = ResultsFiles(results_dir).runs
    if not runs_dir.is_dir():
        raise ValueError(f"{runs_dir}: no such folder (--runs is a results folder holding runs/)")
    if Path(out).exists() and not Path(out).is_dir():
        raise ValueError(f"--out {out} is a file; want a folder for the tables")
    with ResultsFiles(out).lock():
        protocol, path = read_protocol(results_dir)
        runs, ablations = _table_order(protocol, runs_on_disk(runs_dir))
        for dropped in check_rerun(out, runs, force):
            log(f"--force: dropping {dropped}")
        wall = training_wall_s(runs_dir, runs)
        header = (f"command: `{command_line()}`  \nrevision: `{git_revision()}`  \n"
                  f"from the run folders in {runs_dir} (no training, no evaluation); training "
                  f"wall time summed over the runs: {wall / 60:.0f} min ({WALL_NOTE})")
        tables = render_tables(out, runs, ablations, "Table II, from the run folders", header,
                               backend, runs_dir=runs_dir,
                               preregistered=recorded_preregistered(protocol, str(path)),
                               check_progress=_check_started(protocol))
        for path in tables.remove:
            if path.exists():
                log(f"removed {path} (of earlier tables; these do not produce it)")
        tables.write()
        return tables.notes
