"""The presets' results side by side with the paper's Table II.

`socialdrive compare` reads results folders already written (`reproduce --out`, one per preset:
its table2.csv, ablations.csv when there is one, its run folders) and the `voi --csv` file of each
preset, and writes into one folder:

* `README.md`: success and collision rates per method and preset (the pooled rows of each
  table2.csv: mean over training seeds with its Student-t 95 % interval, and the seed count)
  beside the paper's printed Table II; each preset's value of information (the scripted
  oracle against the best blind rule); the hypotheses of each preset's design (`hypotheses.analyse`
  with `design_for` its methods: H1-H3, H1-H5 on `us101`) on the per-seed
  rows; pre-registered where the folder's protocol.json names a protocol that
  `protocols.PROTOCOLS` records as pre-registered, exploratory otherwise: a fact of the
  protocol, not of which files a folder holds);
  each preset's highway-env check taken together (its evaluations on disk, how many agree
  with the batch's within their intervals, the mean difference of the rates: exploratory);
* `seed_spread.png`: every seed's success and collision rate per method and preset, with the
  mean and its interval;
* `reward_curves.png`: the training return of DQN, DQN-YI and DQN-oracle (and of the arms of
  the preset's design, `hypotheses.design_for`), one panel per preset.

Nothing is trained or evaluated here; the numbers are those on disk.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from socialdrive.atomic import atomic_write_files
from socialdrive.runs.evaluate import METRICS
from socialdrive.runs.folder import ResultsFiles, RunFiles
from socialdrive.runs.trainers import is_check
from socialdrive.studies.learners.curves import draw_reward_curves, episode_returns, figure_png
from socialdrive.studies.learners.hypotheses import (
    BASELINE,
    INFERRED,
    ORACLE,
    Design,
    analyse,
    design_for,
    holm,
)
from socialdrive.studies.learners.protocols import PROTOCOLS, recorded_preregistered
from socialdrive.studies.learners.table import (
    PAPER_TABLE_II,
    highway_checks,
    highway_picks,
    method_order,
    overlaps,
    pooled_check,
)

#: the learners the reward-curve panels show (the hypotheses' three)
CURVE_METHODS = (BASELINE, INFERRED, ORACLE)
FILES = ("README.md", "seed_spread.png", "reward_curves.png")
#: the intention's value to the look-ahead planner (planner-informed - planner-blind)
_VOI_PLANNER = ("voi_planner", "voi_planner_lo", "voi_planner_hi")
_VOI_NEEDS = ("preset", "oracle_success", "best_blind", "voi_success", "voi_lo", "voi_hi",
              "episodes", "revision")


@dataclass(frozen=True)
class PresetResults:
    """One preset's numbers as read from disk."""

    name: str
    folder: Path
    pooled: dict[str, dict[str, float]]  # method -> the table's pooled row
    per_seed: dict[str, dict[int, dict[str, float]]]  # method -> seed -> row
    preregistered: bool  # its protocol.json names a pre-registered protocol (protocols.py)
    voi: dict[str, Any] | None  # the `voi --csv` row
    protocol: dict[str, Any] | None = None  # the folder's protocol.json, when readable


def _read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in ("method", "seed", *METRICS) if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: not a Table II CSV (missing column(s) {missing})")
        return list(reader)


def _number(path: Path, line: int, key: str, text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{path}, line {line}: {key}={text!r} is not a number") from None


def read_preset(name: str, folder: str | Path, voi_csv: str | Path | None = None
                ) -> PresetResults:
    """The pooled and per-seed rows of `folder`'s table2.csv (and ablations.csv, for the methods
    table2 does not hold) and the row of `voi_csv`; ValueError naming the file on bad input."""
    files = ResultsFiles(folder)
    if not files.table2_csv.is_file():
        raise ValueError(f"--results {name}={folder}: no {files.table2_csv} (run `socialdrive "
                         f"reproduce --out {folder}` or `socialdrive table` first)")
    pooled: dict[str, dict[str, float]] = {}
    per_seed: dict[str, dict[int, dict[str, float]]] = {}
    for path in (files.table2_csv, files.ablations_csv):
        if not path.is_file():
            continue
        seen = set(pooled) | set(per_seed)
        for line, row in enumerate(_read_rows(path), start=2):
            method = row["method"]
            if method in seen:  # ablations.csv repeats DQN and DQN-YI of table2.csv
                continue
            values = {k: _number(path, line, k, row[k]) for k in
                      (*METRICS, *(f"{m}_{e}" for m in METRICS for e in ("lo", "hi")))}
            if row["seed"] == "all":
                pooled[method] = values
            else:
                try:
                    seed = int(row["seed"])
                except ValueError:
                    raise ValueError(f"{path}, line {line}: seed={row['seed']!r} is neither a "
                                     f"whole number nor 'all'") from None
                per_seed.setdefault(method, {})[seed] = values
    for method, seeds in per_seed.items():
        if method not in pooled and len(seeds) == 1:  # one seed: its row is the pooled row
            pooled[method] = next(iter(seeds.values()))
    protocol = None
    if files.protocol.is_file():
        try:
            protocol = json.loads(files.protocol.read_text())
        except ValueError as exc:
            raise ValueError(f"{files.protocol}: not JSON ({exc})") from None
    protocol = protocol if isinstance(protocol, dict) else None
    voi = read_voi(voi_csv) if voi_csv is not None else None
    if voi is not None:
        preset = folder_preset(files, protocol)
        if preset is None:
            raise ValueError(f"--voi {name}={voi_csv}: cannot tell the preset of {folder} (no "
                             f"protocol.json, no run.json under runs/) to check it against the "
                             f"file's preset {voi['preset']!r}")
        if voi["preset"] != preset:
            raise ValueError(f"--voi {name}={voi_csv}: a VOI of preset {voi['preset']!r}, but "
                             f"{folder} holds runs of preset {preset!r}; give that preset's "
                             f"`socialdrive voi --preset {preset} --csv` file")
    return PresetResults(name, Path(folder), pooled, per_seed, recorded_preregistered(protocol, str(files.protocol)),
                         voi, protocol)


def folder_preset(files: ResultsFiles, protocol: Mapping[str, Any] | None) -> str | None:
    """The preset the folder's runs were trained on: protocol.json's, else the run manifests'
    (their env_config; "paper" when none is set); None when neither is there. ValueError when
    the run manifests disagree."""
    if protocol is not None:
        if protocol.get("preset"):
            return str(protocol["preset"])
        if protocol.get("protocol") in PROTOCOLS:
            return PROTOCOLS[protocol["protocol"]].preset
        env = (protocol.get("settings") or {}).get("env_config") or {}
        return str(env.get("preset") or "paper")
    seen: dict[str, Path] = {}
    for manifest in sorted(files.runs.glob(f"*/seed*/{RunFiles.MANIFEST}")):
        settings = RunFiles.at(manifest.parent).read_manifest().get("settings") or {}
        seen.setdefault(str((settings.get("env_config") or {}).get("preset") or "paper"),
                        manifest)
    if len(seen) > 1:
        raise ValueError(f"{files.runs}: runs of several presets ({', '.join(sorted(seen))}), "
                         f"e.g. {', '.join(str(p) for p in seen.values())}")
    return next(iter(seen), None)


def _source(p: PresetResults) -> str:
    d = p.protocol or {}
    line = f"- **{p.name}**: `{p.folder.as_posix()}`"
    progress = d.get("progress") or {}
    if d.get("protocol") and progress:
        state = "complete" if progress.get("complete") else "**partial**"
        check = progress.get("highway_check")
        if isinstance(check, dict) and not progress.get("complete"):
            state = (f"highway-env check {check.get('finished')} of "
                     f"{check.get('evaluations')} evaluations, **partial**")
        line += (f", protocol `{d['protocol']}`: {progress.get('finished')} of "
                 f"{progress.get('runs')} runs ({state})")
    if d.get("command"):
        line += f"; tables by `{d['command']}` at `{d.get('revision', '?')}`"
    return line


def read_voi(path: str | Path) -> dict[str, Any]:
    """The one row of a `socialdrive voi --csv` file."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--voi: no file {p} (write it with `socialdrive voi --csv {p}`)")
    try:
        with p.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as exc:  # a binary file, say: name it, not the codec
        raise ValueError(f"{p}: not a `socialdrive voi --csv` file (not CSV text: {exc})"
                         ) from exc
    if len(rows) != 1:
        raise ValueError(f"{p}: want one row (a `socialdrive voi --csv` file), found {len(rows)}")
    missing = [k for k in _VOI_NEEDS if k not in rows[0]]
    if missing:
        raise ValueError(f"{p}: not a `socialdrive voi --csv` file (missing {missing})")
    row: dict[str, Any] = dict(rows[0])
    for k in ("oracle_success", "voi_success", "voi_lo", "voi_hi", "episodes",
              f"{row['best_blind']}_success"):
        row[k] = _number(p, 2, k, row.get(k))
    for k in _VOI_PLANNER:  # files written before the planners have none
        row[k] = _number(p, 2, k, row[k]) if row.get(k) not in (None, "", "nan") else None
    return row


def _cell(pooled: Mapping[str, float] | None, n: int, metric: str) -> str:
    if pooled is None:
        return ""
    v, lo, hi = (100 * pooled[f"{metric}{s}"] for s in ("", "_lo", "_hi"))
    return f"{v:.1f} [{lo:.1f}, {hi:.1f}] ({n})"


def _methods(presets: Sequence[PresetResults]) -> list[str]:
    present = {m for p in presets for m in p.pooled}
    return [m for m in method_order() if m in present]


def render_markdown(presets: Sequence[PresetResults], header: str) -> str:
    names = [p.name for p in presets]
    lines = ["# The presets side by side with the paper's Table II", "", header, "",
             "Each cell: mean over training seeds, Student-t 95 % interval across seeds, "
             "(seeds); one seed: its Wilson interval over its episodes. Every run is evaluated "
             "on the same 5000 episodes of its preset (batch backend). Paper: Table II as "
             "printed (one run, no interval).", "", "Sources:", "",
             *(_source(p) for p in presets), ""]
    for metric, title in (("success_rate", "Success %"), ("collision_rate", "Collision %")):
        lines += [f"## {title}", "", "| method | paper's Table II | " + " | ".join(names) + " |",
                  "| --- | --- | " + " | ".join("---" for _ in names) + " |"]
        col = 1 if metric == "success_rate" else 0
        for m in _methods(presets):
            paper = PAPER_TABLE_II.get(m)
            cells = [_cell(p.pooled.get(m), len(p.per_seed.get(m, {})) or 1, metric)
                     for p in presets]
            lines.append(f"| {m} | {'' if paper is None else f'{paper[col]:.2f}'} | "
                         + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## The value of information (scripted drivers, `socialdrive voi`)", "",
              "The oracle (the gap rule told every TV's intention) against the best blind "
              "policy (the gap rules and, where it ran, the blind look-ahead planner) on the "
              "same episodes: voi_success = success(oracle) - success(best blind), points, "
              "paired bootstrap 95 % over episodes; voi_planner = success(planner-informed) - "
              "success(planner-blind), the intention's value to the planner (docs/studies/"
              "voi.md).", "",
              "| preset | episodes | oracle success % | best blind | its success % | "
              "voi_success | voi_planner | revision |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for p in presets:
        v = p.voi
        if v is None:
            lines.append(f"| {p.name} | | | | | not given (--voi) | | |")
            continue
        planner = ("not run" if v.get("voi_planner") is None else
                   f"{v['voi_planner']:+.2f} [{v['voi_planner_lo']:+.2f}, "
                   f"{v['voi_planner_hi']:+.2f}]")
        lines.append(f"| {p.name} | {v['episodes']:.0f} | {v['oracle_success']:.2f} | "
                     f"{v['best_blind']} | {v[v['best_blind'] + '_success']:.2f} | "
                     f"{v['voi_success']:+.2f} [{v['voi_lo']:+.2f}, {v['voi_hi']:+.2f}] | "
                     f"{planner} | `{v['revision']}` |")
    lines += ["", "## The hypotheses", "",
              "Each preset's pre-registered design (`hypotheses.design_for` its methods): H1 "
              "DQN-YI - DQN and H2 DQN-oracle - DQN (the value of information to a learner), and "
              "on `us101` their variants with the intention inputs aligned with the rows and "
              "H5 (DQN-YI-belief-aligned - DQN-YI-aligned); difference of the means over seeds "
              "in points, Welch 95 % interval, Holm's adjustment over the preset's family (its "
              "four tests, six with H5). H3: the share of H2's value DQN-YI (and the belief "
              "method) recovers, percentile bootstrap over seeds (docs/studies/preregistered.md, "
              "docs/studies/us101.md; studies/learners/hypotheses.py). *Pre-registered* on the "
              "presets of a pre-registered protocol; *exploratory* elsewhere (the paper "
              "preset's runs came before the pre-registration).", "",
              "| preset | status | test | seeds | success, points | Holm p | collision, points "
              "| Holm p | verdict |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    shares = []
    for p in presets:
        status = "pre-registered" if p.preregistered else "exploratory"
        design = design_for(p.per_seed)
        result = analyse(p.per_seed, design)
        if result is None:
            lines.append(f"| {p.name} | {status} | | | {', '.join(design.methods)} need 2 "
                         f"seeds or more each | | | | |")
            continue
        for hyp, method, reference in design.comparisons:
            t = {x["endpoint"]: x for x in result["tests"] if x["hypothesis"] == hyp}
            s, c = t["success_rate"], t["collision_rate"]
            lines.append(
                f"| {p.name} | {status} | {hyp}: {method} - {reference} | {s['n_seeds']} vs "
                f"{s['n_seeds_dqn']} | {100 * s['difference']:+.2f} [{100 * s['lo']:+.2f}, "
                f"{100 * s['hi']:+.2f}] | {s['p_holm']:.3f} | {100 * c['difference']:+.2f} "
                f"[{100 * c['lo']:+.2f}, {100 * c['hi']:+.2f}] | {c['p_holm']:.3f} | "
                f"{result['verdicts'][hyp]} |")
        for estimate, share in result["shares"].items():
            r = share["success_rate"]
            est = (f"undefined ({design.oracle} not above {design.baseline})"
                   if r["estimate"] is None else f"{r['estimate']:.2f}" + (
                       "" if r["lo"] is None else f" [{r['lo']:.2f}, {r['hi']:.2f}]"))
            of = "" if estimate == design.inferred else f" ({estimate})"
            shares.append(f"- {p.name} ({status}): H3{of} on success = {est}; interpreted only "
                          f"where H2 is supported (here: {result['verdicts']['H2']})")
    lines += ["", *shares, "", *_holm_all(presets), "", *_check_section(presets), "",
              "![per-seed spread](seed_spread.png)", "", "![reward curves](reward_curves.png)",
              ""]
    return "\n".join(lines)


def _check_section(presets: Sequence[PresetResults]) -> list[str]:
    """The highway-env check of each preset's folder: its evaluations on disk (each method's
    worst and best seed, `table.highway_picks`), how many agree with the batch backend's
    (intervals overlapping on success and on collision), and the runs taken together
    (`table.pooled_check`)."""
    lines = ["## The highway-env check", "",
             "Each method's worst and best seed evaluated again on highway-env (the protocol's "
             "check; the tables' notes give each one): the evaluations on disk, how many have "
             "both backends' Wilson intervals overlapping on success and on collision, and, "
             "taken together (exploratory, no protocol registers it), the mean over the checked "
             "runs of highway-env's rate minus the batch backend's, points, normal 95 % "
             "interval, and in how many runs highway-env's is the higher.", "",
             "| preset | evaluations | intervals overlap | success, highway-env - batch | "
             "collision, highway-env - batch |", "| --- | --- | --- | --- | --- |"]
    for p in presets:
        runs = ResultsFiles(p.folder).runs
        picks = highway_picks({m: s for m, s in p.per_seed.items() if not is_check(m)})
        checks = highway_checks(runs, picks)
        if not checks:
            lines.append(f"| {p.name} | none on disk | | | |")
            continue
        pooled = pooled_check(checks)
        cells = ["one evaluation" if pooled is None else
                 "{:+.2f} [{:+.2f}, {:+.2f}], {} of {}".format(
                     *(100 * v for v in pooled[name][:3]), pooled[name][3], len(checks))
                 for name in ("success_rate", "collision_rate")]
        lines.append(f"| {p.name} | {len(checks)} | {sum(map(overlaps, checks))} of "
                     f"{len(checks)} | " + " | ".join(cells) + " |")
    return lines


def _holm_all(presets: Sequence[PresetResults]) -> list[str]:
    """The first pre-registration's table beside: Holm over every test of the presets
    pre-registered with its design (H1 and H2 of DQN-YI and DQN-oracle, four per preset:
    `interactive`, `dense`), next to each preset's own Holm over four. (The `us101`
    pre-registration declares its own family of six, not this one.)"""
    tests = []
    for p in presets:
        first = p.preregistered and design_for(p.per_seed) == Design()
        result = analyse(p.per_seed, Design()) if first else None
        if result is not None:
            tests += [(p.name, t) for t in result["tests"]]
    if len({name for name, _ in tests}) < 2:
        return []
    adjusted = holm([t["p"] for _, t in tests])
    lines = [f"Holm's correction over all {len(tests)} tests of the presets pre-registered "
             f"with H1-H3 (reported beside the per-preset family, as pre-registered):", "",
             "| preset | test | endpoint | Welch p | Holm p (preset's 4) | Holm p (all) |",
             "| --- | --- | --- | --- | --- | --- |"]
    for (name, t), p_all in zip(tests, adjusted, strict=True):
        lines.append(f"| {name} | {t['hypothesis']}: {t['comparison']} | "
                     f"{t['endpoint'].removesuffix('_rate')} | {t['p']:.4f} | "
                     f"{t['p_holm']:.4f} | {p_all:.4f} |")
    return lines


def seed_spread_png(presets: Sequence[PresetResults]) -> bytes:
    """One column per preset, rows success % and collision %: each seed a dot, the mean and its
    95 % interval a bar (PNG bytes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(presets), figsize=(4.2 * len(presets) + 1, 7.5),
                             sharey="row", squeeze=False)
    rng = np.random.default_rng(0)  # jitter only
    for j, p in enumerate(presets):
        methods = _methods([p])
        arms = design_for(p.per_seed).methods
        for i, metric in enumerate(("success_rate", "collision_rate")):
            ax = axes[i][j]
            for x, m in enumerate(methods):
                seeds = p.per_seed.get(m, {})
                if not seeds:
                    continue
                y = 100 * np.array([seeds[k][metric] for k in sorted(seeds)])
                ax.plot(x + rng.uniform(-0.18, 0.18, y.size), y, "o", ms=3.5, alpha=0.6,
                        color="tab:blue" if m in arms else "tab:gray")
                q = p.pooled[m]
                ax.errorbar([x + 0.3], [100 * q[metric]],
                            yerr=[[100 * (q[metric] - q[f"{metric}_lo"])],
                                  [100 * (q[f"{metric}_hi"] - q[metric])]],
                            fmt="_", ms=12, color="k", capsize=3, lw=1.2)
            ax.set_xticks(range(len(methods)))
            ax.set_xticklabels(methods, rotation=60, ha="right", fontsize=8)
            ax.grid(alpha=0.3, axis="y")
            if i == 0:
                ax.set_title(p.name)
            if j == 0:
                ax.set_ylabel({"success_rate": "success %", "collision_rate": "collision %"}[
                    metric] + " per training seed")
    fig.suptitle("Per-seed spread: a dot = one training seed (its evaluation episodes; blue: the "
                 "arms of the preset's hypotheses)\nblack = mean over seeds, Student-t 95 %",
                 fontsize=10)
    try:
        fig.tight_layout()
        return figure_png(fig, dpi=110)
    finally:
        plt.close(fig)


def curve_returns(p: PresetResults) -> dict[str, list[np.ndarray]]:
    """The training returns of DQN, DQN-YI and DQN-oracle of the preset, and of the arms of
    its design (`hypotheses.design_for`: on `us101` the aligned ones and the belief method),
    per seed."""
    runs = ResultsFiles(p.folder).runs
    methods = design_for(p.per_seed).methods
    return {m: [episode_returns(RunFiles(runs, m, k)) for k in sorted(p.per_seed[m])]
            for m in dict.fromkeys((*CURVE_METHODS, *methods)) if p.per_seed.get(m)}


def curves_png(presets: Sequence[PresetResults],
               returns: Mapping[str, Mapping[str, Sequence[np.ndarray]]],
               window: int = 100) -> bytes:
    """The reward curves, one panel per preset (`returns[preset name]`: `curve_returns`), as
    PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(presets), figsize=(5.5 * len(presets), 4.2), sharey=True,
                             squeeze=False)
    try:
        for ax, p in zip(axes[0], presets, strict=True):
            draw_reward_curves(ax, returns[p.name], window)
            ax.set_title(p.name)
        fig.suptitle("Training return: mean over seeds, band = min..max over seeds",
                     fontsize=10)
        fig.tight_layout()
        return figure_png(fig, dpi=110)
    finally:
        plt.close(fig)


CURVES_LINK = "![reward curves](reward_curves.png)"


def write_compare(presets: Sequence[PresetResults], out: str | Path, header: str,
                  force: bool = False) -> tuple[list[Path], list[Path]]:
    """Write the comparison into `out` (README.md, seed_spread.png and, when a preset has runs
    of DQN, DQN-YI or DQN-oracle, reward_curves.png): every input read and every file drawn
    first, then all written together or none (`atomic.atomic_write_files`), holding `out`'s
    results-folder lock; a file of the set this comparison does not produce is removed.
    ValueError (nothing written) when a preset lacks the episode logs its reward curves need,
    or, unless `force`, when `out` holds a README.md that is not a comparison's or a comparison
    of presets this one drops. Returns (the files written, the files removed)."""
    out = Path(out)
    readme, spread, curves = (out / name for name in FILES)
    with ResultsFiles(out).lock():
        returns = {}
        for p in presets:
            try:
                returns[p.name] = curve_returns(p)
            except FileNotFoundError as exc:
                raise ValueError(
                    f"--results {p.name}={p.folder}: {exc}: the reward curves need the run "
                    f"folders (runs/) of the DQN, DQN-YI and DQN-oracle seeds its tables hold; "
                    f"give the results folder with its runs/") from None
        drawn = any(returns.values())
        md = render_markdown(presets, header)
        if not drawn:  # no curves to draw: no figure, and the README links none
            md = md.replace(f"{CURVES_LINK}\n", "")
        _check_earlier(readme, md, [p.name for p in presets], force)
        files: dict[Path, str | bytes] = {readme: md, spread: seed_spread_png(presets)}
        if drawn:
            files[curves] = curves_png(presets, returns)
        stale = [path for path in (readme, spread, curves) if path not in files
                 and path.exists()]
        return atomic_write_files(files, stale), stale


def _check_earlier(readme: Path, md: str, names: Sequence[str], force: bool) -> None:
    """Unless `force`: ValueError when `readme` (on disk) is not a comparison's README, or is
    that of a comparison of presets `names` drops (its "Sources:" list)."""
    if force or not readme.is_file():
        return
    old = readme.read_text(errors="replace").splitlines()
    if old[:1] != md.splitlines()[:1]:
        raise ValueError(f"--out {readme.parent}: its {readme.name} is not a comparison's "
                         f"(`socialdrive compare` writes its own {readme.name} there); give "
                         f"another --out, or --force to replace it")
    earlier, listing = [], False
    for line in old:
        if line == "Sources:":
            listing = True
        elif listing and line.startswith("- **") and "**:" in line:
            earlier.append(line[4:line.index("**:")])
        elif listing and earlier and not line.strip():
            break
    dropped = [name for name in earlier if name not in names]
    if dropped:
        raise ValueError(f"--out {readme.parent} holds a comparison of {', '.join(earlier)}; "
                         f"this one would drop {', '.join(dropped)}; give --force to replace "
                         f"it, or another --out")
