"""H1-H3 of the pre-registration (docs/studies/preregistered.md), from the
per-seed evaluations of DQN, DQN-YI and DQN-oracle.

- H1 (DQN-YI - DQN) and H2 (DQN-oracle - DQN), each on the success rate (primary) and the
  collision rate (secondary): the difference of the means over seeds, its Welch 95 % interval
  (`comparisons.welch_difference`), Welch's two-sided p (`scipy.stats.ttest_ind(equal_var=False)`)
  and Holm's step-down adjustment over the four p. Supported when the success difference is
  > 0 with Holm p < 0.05 and the collision interval is not above 0; "on both endpoints" when
  the collision difference is also < 0 with Holm p < 0.05.
- H3, the share of the oracle's value that DQN-YI recovers: (DQN - YI) / (DQN - oracle) on the
  collision rate, (YI - DQN) / (oracle - DQN) on the success rate (means over seeds), with a
  percentile bootstrap interval over seeds (each resample redraws each method's seeds with
  replacement, independently; `H3_RESAMPLES` resamples, seed `H3_SEED`), over the resamples
  whose denominator is > 0, and the fraction of such resamples.

`hypotheses_texts` renders `hypotheses.md` and `hypotheses.csv` (`folder.ResultsFiles`), which
`table.render_tables` puts with the tables they come from (one set of files, written together).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from socialdrive.studies.learners.comparisons import welch_difference

BASELINE, INFERRED, ORACLE = "DQN", "DQN-YI", "DQN-oracle"
#: (hypothesis, method compared with DQN)
COMPARISONS = (("H1", INFERRED), ("H2", ORACLE))


@dataclass(frozen=True)
class Design:
    """The arms of a pre-registration's hypotheses: H1 `inferred` - `baseline`, H2 `oracle` -
    `baseline`, H3 the share of H2 that `inferred` recovers; with `belief`, H5 `belief` -
    `inferred` (one Holm family with H1 and H2) and the belief's share beside H3's."""

    baseline: str = BASELINE
    inferred: str = INFERRED
    oracle: str = ORACLE
    belief: str | None = None
    page: str = "docs/studies/preregistered.md"

    @property
    def methods(self) -> tuple[str, ...]:
        return tuple(m for m in (self.baseline, self.inferred, self.oracle, self.belief) if m)

    @property
    def comparisons(self) -> tuple[tuple[str, str, str], ...]:
        """(hypothesis, method, the method it is compared with)."""
        out = (("H1", self.inferred, self.baseline), ("H2", self.oracle, self.baseline))
        return out + ((("H5", self.belief, self.inferred),) if self.belief else ())

    @property
    def title(self) -> str:
        return "H1-H5" if self.belief else "H1-H3"


#: the designs, in the order they are tried (`design_for`): the experiment on `us101` (the
#: intention inputs aligned with the rows, the belief filter beside the network), then the
#: first pre-registered experiment's
DESIGNS = (
    Design("DQN", "DQN-YI-aligned", "DQN-oracle-aligned", "DQN-YI-belief-aligned",
           "docs/studies/us101.md"),
    Design(),
)


def design_for(methods: Collection[str]) -> Design:
    """The first of `DESIGNS` whose arms are all among `methods`, else the first pre-registered
    experiment's (which `analysable` then finds wanting)."""
    return next((d for d in DESIGNS if all(m in methods for m in d.methods)), DESIGNS[-1])
#: (endpoint, the direction that supports the hypothesis: +1 more is better, -1 less)
ENDPOINTS = (("success_rate", +1), ("collision_rate", -1))
ALPHA = 0.05
H3_RESAMPLES = 10000
H3_SEED = 12  # fixed before any result (docs/studies/preregistered.md)

CSV_FIELDS = ("hypothesis", "comparison", "endpoint", "n_seeds", "n_seeds_dqn", "estimate",
              "lo", "hi", "p_welch", "p_holm", "supported", "bootstrap_kept")


def welch_test(a: Sequence[float], b: Sequence[float]) -> dict[str, float]:
    """mean(a) - mean(b), its Welch 95 % interval and Welch's two-sided p. With no spread on
    either side (every seed alike) p is 0 when the means differ and 1 when they do not (scipy
    gives nan there)."""
    from scipy.stats import ttest_ind

    d, lo, hi = welch_difference(a, b)
    if lo == hi:
        p = 1.0 if d == 0 else 0.0
    else:
        p = float(ttest_ind(np.asarray(a, float), np.asarray(b, float), equal_var=False).pvalue)
    return {"difference": d, "lo": lo, "hi": hi, "p": p}


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given: sorted ascending, the i-th
    (from 0) of m is max over j <= i of min(1, (m - j) p_(j))."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * float(pvalues[i])))
        adjusted[i] = running
    return adjusted


def recovered_share(dqn: Sequence[float], inferred: Sequence[float], oracle: Sequence[float],
                    sign: int, resamples: int = H3_RESAMPLES, seed: int = H3_SEED
                    ) -> dict[str, Any]:
    """H3 on one endpoint: sign * (inferred - dqn) / (sign * (oracle - dqn)) of the means, i.e.
    (DQN - YI) / (DQN - oracle) with sign -1 (collisions), (YI - DQN) / (oracle - DQN) with +1
    (success); the percentile bootstrap 95 % interval over the resamples whose denominator is
    > 0, and their fraction. `estimate` is None when the denominator is not > 0."""
    x = [np.asarray(v, float) for v in (dqn, inferred, oracle)]
    den = sign * (x[2].mean() - x[0].mean())
    est = float(sign * (x[1].mean() - x[0].mean()) / den) if den > 0 else None
    rng = np.random.default_rng(seed)
    means = [v[rng.integers(0, len(v), size=(resamples, len(v)))].mean(axis=1) for v in x]
    num_b, den_b = sign * (means[1] - means[0]), sign * (means[2] - means[0])
    keep = den_b > 0
    if keep.any():
        lo, hi = (float(q) for q in np.percentile(num_b[keep] / den_b[keep], [2.5, 97.5]))
    else:
        lo = hi = None
    return {"estimate": est, "lo": lo, "hi": hi, "kept": float(keep.mean())}


def verdict(success: Mapping[str, float], collision: Mapping[str, float]) -> str:
    """The pre-registered rule on one comparison's two tests (each a `welch_test` with its
    `p_holm`): supported when the success difference is > 0 with Holm p < `ALPHA` and the
    collision interval is not above 0; on both endpoints when the collision difference is
    also < 0 with Holm p < `ALPHA`."""
    supported = (success["difference"] > 0 and success["p_holm"] < ALPHA
                 and collision["lo"] <= 0)
    both = supported and collision["difference"] < 0 and collision["p_holm"] < ALPHA
    return ("supported on both endpoints" if both
            else "supported" if supported else "not supported")


MIN_SEEDS = 2  # per method of the three, for a Welch test


def analysable(seeds: Mapping[str, Collection[Any]], design: Design | None = None) -> bool:
    """Whether `analyse` has what it needs: the design's arms (`design_for` the methods when
    None) with `MIN_SEEDS` seeds or more each (`seeds[method]`: its seeds, or its per-seed
    summaries)."""
    design = design_for(seeds) if design is None else design
    return all(len(seeds.get(m, ())) >= MIN_SEEDS for m in design.methods)


def analyse(per_run: Mapping[str, Mapping[int, Mapping[str, float]]],
            design: Design | None = None) -> dict[str, Any] | None:
    """The design's hypotheses (`design_for` the methods when None: H1-H3, or H1-H5 without
    H4, which needs the planner's row) from the per-seed summaries (`per_run[method][seed]`),
    or None unless every arm has two seeds or more."""
    design = design_for(per_run) if design is None else design
    if not analysable(per_run, design):
        return None

    def values(method: str, endpoint: str) -> list[float]:
        seeds = per_run[method]
        return [float(seeds[k][endpoint]) for k in sorted(seeds)]

    tests = []
    for hyp, method, reference in design.comparisons:
        for endpoint, sign in ENDPOINTS:
            t = welch_test(values(method, endpoint), values(reference, endpoint))
            tests.append({"hypothesis": hyp, "comparison": f"{method} - {reference}",
                          "method": method, "reference": reference, "endpoint": endpoint,
                          "sign": sign, "n_seeds": len(per_run[method]),
                          "n_seeds_dqn": len(per_run[reference]), **t})
    for t, p_adj in zip(tests, holm([t["p"] for t in tests]), strict=True):
        t["p_holm"] = p_adj
    verdicts = {}
    for hyp, _, _ in design.comparisons:
        succ, coll = (next(t for t in tests if t["hypothesis"] == hyp and t["endpoint"] == e)
                      for e, _ in ENDPOINTS)
        verdicts[hyp] = verdict(succ, coll)
    shares = {design.inferred: {}, **({design.belief: {}} if design.belief else {})}
    for estimate, out in shares.items():
        for endpoint, sign in ENDPOINTS:
            out[endpoint] = recovered_share(values(design.baseline, endpoint),
                                            values(estimate, endpoint),
                                            values(design.oracle, endpoint), sign)
    return {"tests": tests, "verdicts": verdicts, "h3": shares[design.inferred],
            "shares": shares, "design": design}


def render_markdown(result: Mapping[str, Any], header: str = "",
                    preregistered: bool = False) -> str:
    """hypotheses.md: titled as the pre-registration's when `preregistered` (the runs are a
    pre-registered protocol's, `protocols.recorded_preregistered`), exploratory otherwise (the
    same tests on other runs, the paper preset's for one)."""
    design: Design = result.get("design", Design())
    lines = [f"# {design.title} (the pre-registration, {design.page})" if preregistered else
             f"# {design.title}, exploratory (the design of {design.page}; these runs are not "
             f"a pre-registered protocol's)", ""]
    if header:
        lines += [header, ""]
    count = {4: "four", 6: "six"}.get(len(result["tests"]), str(len(result["tests"])))
    lines += ["Difference of the means over seeds (points), Welch 95 % interval, Welch's "
              f"two-sided p, Holm's adjustment over these {count} tests (alpha 0.05).", "",
              "| hypothesis | comparison | endpoint | seeds | difference | Welch 95 % | p | "
              "Holm p |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for t in result["tests"]:
        lines.append(f"| {t['hypothesis']} | {t['comparison']} | {_endpoint(t['endpoint'])} | "
                     f"{t['n_seeds']} vs {t['n_seeds_dqn']} | {100 * t['difference']:+.2f} | "
                     f"[{100 * t['lo']:+.2f}, {100 * t['hi']:+.2f}] | {_p(t['p'])} | "
                     f"{_p(t['p_holm'])} |")
    lines += ["", ("Pre-registered rule" if preregistered else
                  "The pre-registration's rule, applied here as an exploration")
              + ": supported when the success difference is > 0 with Holm "
              "p < 0.05 and the collision interval is not above 0; on both endpoints when the "
              "collision difference is also < 0 with Holm p < 0.05.", ""]
    lines += [f"- **{hyp}** ({method} vs {reference}): {result['verdicts'][hyp]}"
              for hyp, method, reference in design.comparisons]
    base, oracle = design.baseline, design.oracle
    names = " and ".join(result.get("shares", {design.inferred: None}))
    lines += ["", f"H3, the share of the oracle's value {names} recover"
              f"{'s' if ' and ' not in names else ''} (means over seeds; "
              f"percentile bootstrap 95 % over seeds, {H3_RESAMPLES} resamples, seed {H3_SEED}, "
              f"over the resamples whose denominator is > 0). Interpreted only where H2 is "
              f"supported (H2 here: {result['verdicts']['H2']}).", "",
              "| endpoint | share | bootstrap 95 % | resamples with denominator > 0 |",
              "| --- | --- | --- | --- |"]
    for estimate, shares in result.get("shares", {design.inferred: result["h3"]}).items():
        for endpoint, formula in (
                ("collision_rate", f"({base} - {estimate}) / ({base} - {oracle})"),
                ("success_rate", f"({estimate} - {base}) / ({oracle} - {base})")):
            r = shares[endpoint]
            est = ("undefined (denominator <= 0)" if r["estimate"] is None
                   else f"{r['estimate']:.2f}")
            ci = "-" if r["lo"] is None else f"[{r['lo']:.2f}, {r['hi']:.2f}]"
            lines.append(f"| {_endpoint(endpoint)}: {formula} | {est} | {ci} | "
                         f"{r['kept']:.1%} |")
    return "\n".join(lines) + "\n"


def csv_rows(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    rows = [{"hypothesis": t["hypothesis"], "comparison": t["comparison"],
             "endpoint": t["endpoint"], "n_seeds": t["n_seeds"], "n_seeds_dqn": t["n_seeds_dqn"],
             "estimate": t["difference"], "lo": t["lo"], "hi": t["hi"], "p_welch": t["p"],
             "p_holm": t["p_holm"], "supported": result["verdicts"][t["hypothesis"]],
             "bootstrap_kept": ""} for t in result["tests"]]
    design: Design = result.get("design", Design())
    for estimate, shares in result.get("shares", {design.inferred: result["h3"]}).items():
        label = ("recovered share" if estimate == design.inferred
                 else f"recovered share ({estimate})")
        for endpoint, r in shares.items():
            rows.append({"hypothesis": "H3", "comparison": label, "endpoint": endpoint,
                         "n_seeds": "", "n_seeds_dqn": "",
                         **{k: "" if r[k] is None else r[k] for k in ("estimate", "lo", "hi")},
                         "p_welch": "", "p_holm": "", "supported": "",
                         "bootstrap_kept": r["kept"]})
    return rows


def hypotheses_texts(per_run: Mapping[str, Mapping[int, Mapping[str, float]]],
                     header: str = "", preregistered: bool = False) -> tuple[str, str] | None:
    """hypotheses.csv's and hypotheses.md's texts when `analyse` can (`render_markdown`'s
    title says whether `preregistered`); None otherwise."""
    result = analyse(per_run)
    if result is None:
        return None
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows(csv_rows(result))
    return buf.getvalue(), render_markdown(result, header, preregistered)


def _endpoint(name: str) -> str:
    return {"success_rate": "success %", "collision_rate": "collision %"}[name]


def _p(p: float) -> str:
    return "nan" if math.isnan(p) else f"{p:.4f}" if p >= 1e-4 else f"{p:.1e}"
