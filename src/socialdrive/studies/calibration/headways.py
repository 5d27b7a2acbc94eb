"""Time headways in NGSIM's main lanes, and the gaps lane changers accept.

The simulator's stream of target-lane vehicles draws lognormal headways
``h = max(tv_headway_min, median * exp(sigma * z))``; this module measures what the data say.

**Headway.**  For a vehicle (the *follower*) whose NGSIM ``Preceding`` is present in the file
at the same frame and in the same lane, the *time headway* is the bumper gap over the
follower's speed::

    gap_m = y_leader - length_leader - y_follower        (front centres, m)
    headway_s = gap_m / v_follower

(``y`` is the front's longitudinal position; SI through :func:`~socialdrive.ngsim.columns.to_si`
like everything the store holds.)  NGSIM's own ``Time_Headway`` is front to front and is not
used.

**Sampling.**  One value per vehicle per second: the frames whose number is a multiple of
``sample_frames`` (10), the same instants for every vehicle.  Successive values of one vehicle
are still correlated, so the intervals resample *vehicles* (a cluster bootstrap), not rows.
Rows dropped, each counted: not in the lanes asked for; no ``Preceding``; the leader not in the
file at that frame (the sample holds the first 65,535 rows of the period only) or in another
lane; the follower slower than ``min_speed_mps`` (1 m/s: stopped traffic has no meaningful time
headway); a bumper gap <= 0 (overlapping boxes, a position error).

**Fit.**  Lognormal by maximum likelihood: ``median = exp(mean(log h))``, ``sigma =
std(log h)`` (ddof 0, the MLE; equal to ``scipy.stats.lognorm.fit(h, floc=0)``), with
percentile-bootstrap 95 % intervals over vehicles, and the quantiles (inverted CDF, so a
bootstrap replicate's quantile is that of the resampled rows).

**Lane changes.**  For every lane change of the stable-run rule (:mod:`.lanes`) into one of the
lanes, at its lane-change point (the changer's first frame in the target lane):

* *accepted (lag) gap*: from the new follower (the nearest vehicle behind the changer's front in
  the target lane, :func:`~socialdrive.studies.calibration.followers.follower_row`) to the changer, over the
  follower's speed: the same definition as a headway, and as ``time_gap_s`` in
  :mod:`.followers`;
* *lead gap*: from the changer to its leader there, over the changer's speed;
* *entered gap*: the follower's headway to its own leader one frame before the lane-change
  point (the changer still in its old lane): the whole gap the changer cut into;
* *target-lane stream*: every headway in the target lane on that frame before (all vehicles of
  the lane, not sampled): what the stream looked like when the changer went.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.ngsim.lanes import LaneChangeRule, find_lane_changes
from socialdrive.ngsim.store import TrajectoryStore
from socialdrive.studies.calibration.followers import follower_row

MAIN_LANES: tuple[int, ...] = (1, 2, 3, 4, 5)
#: Quantiles reported (the 1st and 2nd for ``tv_headway_min``).
QUANTILES: tuple[float, ...] = (0.01, 0.02, 0.05, 0.10, 0.25, 0.50, 0.75, 0.90, 0.95)

HEADWAY_COLUMNS: tuple[str, ...] = (
    "recording", "vehicle_id", "frame", "lane", "v_class", "leader_id", "leader_class",
    "v_mps", "leader_v_mps", "gap_m", "headway_s",
)
LANE_CHANGE_COLUMNS: tuple[str, ...] = (
    "recording", "ego_id", "lc_frame", "from_lane", "to_lane", "follower_id", "ego_v_mps",
    "follower_v_mps", "accepted_gap_m", "accepted_headway_s", "lead_gap_m", "lead_headway_s",
    "entered_gap_m", "entered_headway_s",
)

#: Follower-speed bins of the report (m/s): the sample is congested, the simulator is not.
SPEED_BINS: tuple[tuple[float, float], ...] = ((1.0, 10.0), (10.0, 15.0), (15.0, 20.0),
                                               (20.0, float("inf")))

_REC_SHIFT, _VID_SHIFT = 50, 25  # packed key: recording | vehicle id (25 bits) | frame (25 bits)


@dataclass(frozen=True)
class HeadwayRule:
    """Lanes, sampling interval (frames of 0.1 s) and the speed below which a follower is dropped."""

    lanes: tuple[int, ...] = MAIN_LANES
    sample_frames: int = 10
    min_speed_mps: float = 1.0

    def __post_init__(self) -> None:
        if not self.lanes or self.sample_frames < 1 or not self.min_speed_mps >= 0:
            raise ValueError(f"bad headway rule {self}: lanes non-empty, sample_frames >= 1, "
                             "min_speed_mps >= 0 required")


def parse_lanes(spec: str) -> tuple[int, ...]:
    """``"1..5"`` or ``"1,2,4"`` (or a mix: ``"1..3,5"``) -> sorted lane ids (each 1-99).

    Raises:
        ValueError: not of that form, an empty range, or a lane outside 1-99.
    """
    lanes: set[int] = set()
    for part in spec.replace(" ", "").split(","):
        try:
            if ".." in part:
                lo, hi = (int(s) for s in part.split(".."))
                if lo > hi:
                    raise ValueError
                lanes.update(range(lo, hi + 1))
            else:
                lanes.add(int(part))
        except ValueError:
            raise ValueError(f"--lanes {spec!r}: give lanes as 1..5 or 1,2,3") from None
    if not lanes or min(lanes) < 1 or max(lanes) > 99:
        raise ValueError(f"--lanes {spec!r}: lanes are 1-99 (US-101: 1-5 main, 6 auxiliary, "
                         "7 on-ramp, 8 off-ramp)")
    return tuple(sorted(lanes))


def _keys(rec: np.ndarray, vid: np.ndarray, frame: np.ndarray) -> np.ndarray:
    return ((rec.astype(np.int64) << _REC_SHIFT) | (vid.astype(np.int64) << _VID_SHIFT)
            | frame.astype(np.int64))


def leader_rows(store: TrajectoryStore) -> np.ndarray:
    """For every store row, the row of its ``Preceding`` at the same frame of the same
    recording; -1 when it has none (0) or the leader is not in the file at that frame."""
    rec, vid, frame = store["recording"], store["vehicle_id"], store["frame"]
    pre = store["preceding"]
    out = np.full(len(store), -1, dtype=np.int64)
    if not len(store):
        return out
    keys = _keys(rec, vid, frame)  # sorted: the store is sorted by (recording, vehicle, frame)
    has = pre > 0
    target = _keys(rec[has], pre[has], frame[has])
    idx = np.minimum(np.searchsorted(keys, target), len(keys) - 1)
    found = keys[idx] == target
    out[np.flatnonzero(has)[found]] = idx[found]
    return out


def bumper_gap(store: TrajectoryStore, follower: np.ndarray, leader: np.ndarray) -> np.ndarray:
    """Leader's rear minus the follower's front (m), rows in the store."""
    return store["y"][leader] - store["length"][leader] - store["y"][follower]


@dataclass
class HeadwayTables:
    """Sampled headways (one row each), the lane changes' gaps, the target-lane stream at the
    lane changes (``lc_index`` into ``lane_changes``), and the counts of what was dropped."""

    headways: pd.DataFrame
    lane_changes: pd.DataFrame
    lc_stream: pd.DataFrame
    counts: dict[str, int] = field(default_factory=dict)


def _headway_frame(store: TrajectoryStore, rows: np.ndarray, lead: np.ndarray) -> pd.DataFrame:
    gap = bumper_gap(store, rows, lead)
    v = store["v"][rows]
    return pd.DataFrame({
        "recording": store.recordings[store["recording"][rows]].astype(np.int64),
        "vehicle_id": store["vehicle_id"][rows], "frame": store["frame"][rows],
        "lane": store["lane"][rows], "v_class": store["v_class"][rows],
        "leader_id": store["vehicle_id"][lead], "leader_class": store["v_class"][lead],
        "v_mps": v, "leader_v_mps": store["v"][lead], "gap_m": gap, "headway_s": gap / v,
    }, columns=list(HEADWAY_COLUMNS))


def _valid(store: TrajectoryStore, rows: np.ndarray, lead: np.ndarray, rule: HeadwayRule
           ) -> np.ndarray:
    """Of rows with a leader found: leader in the same lane, follower fast enough, gap > 0."""
    ok = store["lane"][lead] == store["lane"][rows]
    ok &= store["v"][rows] >= rule.min_speed_mps
    return ok & (bumper_gap(store, rows, lead) > 0)


def measure_headways(store: TrajectoryStore, rule: HeadwayRule | None = None,
                     lc_rule: LaneChangeRule | None = None) -> HeadwayTables:
    """The sampled headways of a store and the gaps at its lane changes (module docstring).

    Raises:
        ValueError: the store holds no row in ``rule.lanes``, or none with a measurable headway.
    """
    rule = rule or HeadwayRule()
    leader = leader_rows(store)
    lane, frame, v = store["lane"], store["frame"], store["v"]
    in_lanes = np.isin(lane, rule.lanes)
    if not in_lanes.any():
        raise ValueError(f"{store.path}: no rows in lanes {_lanes_text(rule.lanes)} (lanes in "
                         f"the file: {sorted(set(lane.tolist()))})")
    sampled = in_lanes & (frame % rule.sample_frames == 0)
    has_pre = sampled & (store["preceding"] > 0)
    found = has_pre & (leader >= 0)
    rows = np.flatnonzero(found)
    lead = leader[rows]
    same_lane = lane[lead] == lane[rows]
    fast = v[rows] >= rule.min_speed_mps
    positive = bumper_gap(store, rows, lead) > 0
    keep = same_lane & fast & positive
    counts = {
        "rows in the lanes": int(in_lanes.sum()),
        "rows on the sampled frames": int(sampled.sum()),
        "no Preceding": int((sampled & (store["preceding"] <= 0)).sum()),
        "leader not in the file at that frame": int((has_pre & (leader < 0)).sum()),
        "leader in another lane": int((~same_lane).sum()),
        f"follower slower than {rule.min_speed_mps:g} m/s": int((same_lane & ~fast).sum()),
        "bumper gap <= 0": int((same_lane & fast & ~positive).sum()),
        "headways kept": int(keep.sum()),
    }
    if not keep.any():
        raise ValueError(f"{store.path}: no measurable headway in lanes "
                         f"{_lanes_text(rule.lanes)} (counts: {counts})")
    headways = _headway_frame(store, rows[keep], lead[keep])
    lcs, stream = _lane_change_gaps(store, leader, rule, lc_rule)
    counts["vehicles"] = int(headways.groupby(["recording", "vehicle_id"]).ngroups)
    counts["lane changes into the lanes with a follower"] = len(lcs)
    return HeadwayTables(headways=headways, lane_changes=lcs, lc_stream=stream, counts=counts)


def _lanes_text(lanes: Sequence[int]) -> str:
    lanes = sorted(lanes)
    if lanes == list(range(lanes[0], lanes[-1] + 1)) and len(lanes) > 2:
        return f"{lanes[0]}-{lanes[-1]}"
    return ",".join(map(str, lanes))


def _gap_or_nan(store: TrajectoryStore, follower: int | None, leader: int | None,
                rule: HeadwayRule) -> tuple[float, float]:
    """(gap, headway) from follower row to leader row; NaN when either is missing or the
    follower is slower than the rule's minimum (headway only)."""
    if follower is None or leader is None or leader < 0:
        return float("nan"), float("nan")
    gap = float(bumper_gap(store, np.array([follower]), np.array([leader]))[0])
    vf = float(store["v"][follower])
    return gap, (gap / vf if vf >= rule.min_speed_mps else float("nan"))


def _lane_change_gaps(store: TrajectoryStore, leader: np.ndarray, rule: HeadwayRule,
                      lc_rule: LaneChangeRule | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, stream = [], []
    rec_code, vid, frame, lane = (store["recording"], store["vehicle_id"], store["frame"],
                                  store["lane"])
    for change in find_lane_changes(lane, store["segment"], lc_rule):
        r = change.row
        if change.to_lane not in rule.lanes:
            continue
        r_f = follower_row(store, r, change.to_lane)
        if r_f is None:
            continue
        rec, fr = int(rec_code[r]), int(frame[r])
        acc_gap, acc_h = _gap_or_nan(store, r_f, r, rule)
        lead = int(leader[r])
        lead_gap, lead_h = _gap_or_nan(store, r, lead if lead >= 0 and lane[lead] == lane[r]
                                       else None, rule)
        before = store.row(rec, int(vid[r_f]), fr - 1)
        ent_lead = int(leader[before]) if before is not None else -1
        ok = (before is not None and ent_lead >= 0 and lane[before] == change.to_lane
              and lane[ent_lead] == change.to_lane)
        ent_gap, ent_h = _gap_or_nan(store, before if ok else None, ent_lead, rule)
        i = len(rows)
        rows.append({"recording": int(store.recordings[rec]), "ego_id": int(vid[r]),
                     "lc_frame": fr, "from_lane": change.from_lane, "to_lane": change.to_lane,
                     "follower_id": int(vid[r_f]), "ego_v_mps": float(store["v"][r]),
                     "follower_v_mps": float(store["v"][r_f]), "accepted_gap_m": acc_gap,
                     "accepted_headway_s": acc_h, "lead_gap_m": lead_gap,
                     "lead_headway_s": lead_h, "entered_gap_m": ent_gap,
                     "entered_headway_s": ent_h})
        at = store.rows_at(rec, fr - 1)
        at = at[(lane[at] == change.to_lane) & (leader[at] >= 0)].astype(np.int64)
        at = at[_valid(store, at, leader[at], rule)]
        if len(at):
            stream.append(_headway_frame(store, at, leader[at]).assign(lc_index=i))
    lcs = pd.DataFrame(rows, columns=list(LANE_CHANGE_COLUMNS))
    cols = [*HEADWAY_COLUMNS, "lc_index"]
    return lcs, (pd.concat(stream, ignore_index=True)[cols] if stream
                 else pd.DataFrame(columns=cols))


# --- the lognormal fit ---------------------------------------------------------------------

@dataclass(frozen=True)
class LognormalFit:
    """Maximum-likelihood lognormal of a sample, with bootstrap 95 % intervals over groups.

    ``quantiles`` maps q -> the sample's quantile (inverted CDF); ``*_ci`` are (lo, hi); NaN
    intervals when fewer than two groups."""

    n: int
    groups: int
    median: float
    sigma: float
    median_ci: tuple[float, float]
    sigma_ci: tuple[float, float]
    quantiles: dict[float, float]
    quantile_ci: dict[float, tuple[float, float]]


def weighted_quantiles(sorted_x: np.ndarray, weights: np.ndarray, qs: Sequence[float]
                       ) -> np.ndarray:
    """Inverted-CDF quantiles of ``sorted_x`` (ascending) with integer ``weights`` (the last
    axis; leading axes are replicates): the smallest x whose cumulative weight reaches q * W.
    With unit weights this is ``np.quantile(x, q, method="inverted_cdf")``."""
    cw = np.cumsum(weights, axis=-1)
    total = cw[..., -1:]
    out = np.empty((*weights.shape[:-1], len(qs)))
    for j, q in enumerate(qs):
        # first index whose cumulative weight is >= q * W (inverted CDF; q * W exact > 0)
        idx = (cw < q * total).sum(axis=-1)
        out[..., j] = sorted_x[np.minimum(idx, len(sorted_x) - 1)]
    return out


def fit_lognormal(h: np.ndarray, groups: np.ndarray | None = None, *,
                  quantiles: Sequence[float] = QUANTILES, n_boot: int = 2000, seed: int = 0,
                  level: float = 0.95, block: int = 200) -> LognormalFit:
    """Fit ``h`` (> 0) by maximum likelihood; intervals resample ``groups`` (one label per
    value, e.g. the vehicle) with replacement, ``n_boot`` times.

    Raises:
        ValueError: empty, or a value <= 0 or not finite.
    """
    h = np.asarray(h, dtype=np.float64)
    if h.size == 0 or not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise ValueError("a lognormal fit needs at least one finite value, all > 0")
    groups = np.arange(h.size) if groups is None else np.asarray(groups)
    order = np.argsort(h, kind="stable")
    h, groups = h[order], groups[order]
    log_h = np.log(h)
    _, code = np.unique(groups, return_inverse=True)
    g = int(code.max()) + 1
    mu, sd = float(log_h.mean()), float(log_h.std())
    point_q = weighted_quantiles(h, np.ones(h.size, dtype=np.int64), quantiles)
    nan2 = (float("nan"), float("nan"))
    if g < 2:
        return LognormalFit(h.size, g, float(np.exp(mu)), sd, nan2, nan2,
                            dict(zip(quantiles, point_q.tolist(), strict=True)),
                            {q: nan2 for q in quantiles})
    rng = np.random.default_rng(seed)
    draws = np.stack([np.bincount(rng.integers(0, g, size=g), minlength=g)
                      for _ in range(n_boot)])                     # (n_boot, groups)
    per = np.stack([np.bincount(code, minlength=g),
                    np.bincount(code, weights=log_h, minlength=g),
                    np.bincount(code, weights=log_h**2, minlength=g)], axis=1)
    n_b, s1, s2 = (draws @ per).T
    means = s1 / n_b
    sds = np.sqrt(np.maximum(s2 / n_b - means**2, 0.0))
    qb = np.concatenate([weighted_quantiles(h, draws[i:i + block][:, code], quantiles)
                         for i in range(0, n_boot, block)])
    a = (1 - level) / 2

    def ci(x: np.ndarray) -> tuple[float, float]:
        lo, hi = np.quantile(x, [a, 1 - a])
        return float(lo), float(hi)

    return LognormalFit(
        n=h.size, groups=g, median=float(np.exp(mu)), sigma=sd,
        median_ci=ci(np.exp(means)), sigma_ci=ci(sds),
        quantiles=dict(zip(quantiles, point_q.tolist(), strict=True)),
        quantile_ci={q: ci(qb[:, j]) for j, q in enumerate(quantiles)})


def _vehicle_labels(frame: pd.DataFrame, id_column: str = "vehicle_id") -> np.ndarray:
    return (frame["recording"].astype(np.int64).to_numpy() * (1 << 26)
            + frame[id_column].astype(np.int64).to_numpy())


def fit_groups(tables: HeadwayTables, lanes: Sequence[int] = MAIN_LANES, **kw
               ) -> list[tuple[str, LognormalFit]]:
    """The fits of the report: all sampled headways, each lane, cars only, the target-lane
    stream at the lane changes (intervals over lane changes), and the lane changes' accepted,
    lead and entered gaps (intervals over changers)."""
    h = tables.headways
    out = [("all lanes", fit_lognormal(h["headway_s"], _vehicle_labels(h), **kw))]
    for lane in lanes:
        sub = h[h["lane"] == lane]
        if len(sub):
            out.append((f"lane {lane}", fit_lognormal(sub["headway_s"], _vehicle_labels(sub),
                                                       **kw)))
    for lo, hi in SPEED_BINS:
        sub = h[(h["v_mps"] >= lo) & (h["v_mps"] < hi)]
        if len(sub):
            out.append((f"follower {lo:g}-{hi:g} m/s" if np.isfinite(hi) else
                        f"follower >= {lo:g} m/s",
                        fit_lognormal(sub["headway_s"], _vehicle_labels(sub), **kw)))
    cars = h[(h["v_class"] == 2) & (h["leader_class"] == 2)]
    if len(cars):
        out.append(("cars behind cars", fit_lognormal(cars["headway_s"], _vehicle_labels(cars),
                                                      **kw)))
    s = tables.lc_stream
    if len(s):
        out.append(("target lane at lane changes",
                    fit_lognormal(s["headway_s"], s["lc_index"].to_numpy(), **kw)))
    lc = tables.lane_changes
    for col, name in (("accepted_headway_s", "accepted (lag) gap"),
                      ("lead_headway_s", "lead gap"), ("entered_headway_s", "entered gap")):
        sub = lc[lc[col] > 0]
        if len(sub):
            out.append((name, fit_lognormal(sub[col], _vehicle_labels(sub, "ego_id"), **kw)))
    return out


def lognormal_quantiles(fit: LognormalFit, qs: Sequence[float]) -> np.ndarray:
    """The fitted lognormal's quantiles: median * exp(sigma * Phi^-1(q))."""
    from scipy.stats import norm

    return fit.median * np.exp(fit.sigma * norm.ppf(np.asarray(qs, dtype=float)))


def ks_distance(z: np.ndarray) -> float:
    """Kolmogorov-Smirnov distance of a sample to the standard normal."""
    from scipy.stats import norm

    z = np.sort(np.asarray(z, dtype=float))
    cdf = norm.cdf(z)
    n = len(z)
    return float(max((np.arange(1, n + 1) / n - cdf).max(), (cdf - np.arange(n) / n).max()))


# --- the report ----------------------------------------------------------------------------

def _ci(ci: tuple[float, float], digits: int = 2) -> str:
    return f"[{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def summary_markdown(tables: HeadwayTables, fits: list[tuple[str, LognormalFit]], header: str,
                     rule: HeadwayRule | None = None) -> str:
    """headways.md: provenance, what was kept and dropped, the fits, quantiles and caveats."""
    rule = rule or HeadwayRule()
    c = tables.counts
    all_fit = fits[0][1]
    q_cols = " | ".join(f"p{round(q * 100)}" for q in QUANTILES)
    lines = ["# Time headways in NGSIM (bumper gap / follower speed)", "", "```",
             header.rstrip(), "```", "",
             f"Lanes {_lanes_text(rule.lanes)}; one value per vehicle per "
             f"{rule.sample_frames / 10:g} s (frames that are multiples of {rule.sample_frames});"
             f" headway = (y_leader - length_leader - y_follower) / v_follower.", "",
             "| rows | count |", "|---|---:|"]
    lines += [f"| {k} | {n} |" for k, n in c.items()]
    lines += ["", "Lognormal by maximum likelihood (median = exp(mean log h), sigma = std log h, "
              "ddof 0); 95 % percentile-bootstrap intervals (2000 resamples of vehicles; of lane "
              "changes for the target-lane stream; of changers for the gaps); quantiles in s "
              "(inverted CDF).", "",
              f"| group | n | vehicles | lognormal median (s) | sigma | {q_cols} |",
              "|---|---:|---:|---|---|" + "---:|" * len(QUANTILES)]
    for name, f in fits:
        qs = " | ".join(f"{f.quantiles[q]:.2f}" for q in QUANTILES)
        lines.append(f"| {name} | {f.n} | {f.groups} | {f.median:.2f} {_ci(f.median_ci)} | "
                     f"{f.sigma:.3f} {_ci(f.sigma_ci, 3)} | {qs} |")
        if f is all_fit:
            fq = " | ".join(f"{x:.2f}" for x in lognormal_quantiles(f, QUANTILES))
            lines.append(f"| *the all-lanes lognormal's own quantiles* | | | | | {fq} |")
    p1, p2 = all_fit.quantiles[0.01], all_fit.quantiles[0.02]
    h = tables.headways["headway_s"].to_numpy(dtype=float)
    z = (np.log(h) - np.log(all_fit.median)) / all_fit.sigma
    d = ks_distance(z)
    lines += ["", f"Fit quality (all lanes): Kolmogorov-Smirnov distance of log h to the fitted "
              f"normal D = {d:.3f} (the body fits; a p-value would assume independent rows); "
              f"shortest headway {h.min():.2f} s, {np.mean(z < -3):.2%} of the values below "
              f"the fit's -3 sigma ({np.exp(np.log(all_fit.median) - 3 * all_fit.sigma):.2f} s)"
              f" against 0.13 % for a lognormal, {np.mean(z > 3):.2%} above +3 sigma.", "",
              f"1st / 2nd percentile of all lanes: {p1:.2f} s {_ci(all_fit.quantile_ci[0.01])}"
              f", {p2:.2f} s {_ci(all_fit.quantile_ci[0.02])}.", "",
              "Suggested stream keys (from the all-lanes fit): "
              f"`tv_headway_median` = {all_fit.median:.2f}, `tv_headway_sigma` = "
              f"{all_fit.sigma:.2f}, `tv_headway_min` = {p2:.2f} (the 2nd percentile).", ""]
    lc = tables.lane_changes
    if len(lc):
        med = lc[["accepted_headway_s", "lead_headway_s", "entered_headway_s"]].median()
        lines += [f"Lane changes into lanes {_lanes_text(rule.lanes)} with a follower: "
                  f"{len(lc)}; median accepted (lag) gap {med['accepted_headway_s']:.2f} s, "
                  f"lead gap {med['lead_headway_s']:.2f} s, entered gap "
                  f"{med['entered_headway_s']:.2f} s (medians over the lane changes where each "
                  "is measured).", ""]
    lines += ["Caveats:",
              "- The sample is the first 65,535 rows of one 15-minute US-101 period (a few "
              "minutes of traffic), congested (about 14 m/s); the simulator's traffic runs at "
              "about 30 m/s. Time headways in congestion are not those of free flow.",
              "- Rows whose leader is not in the file are dropped (the sample is cut by "
              "vehicle id); the followers kept are not a random subset of the traffic at the "
              "cut's edge.",
              "- 1-s samples of one vehicle are correlated; the intervals resample vehicles, "
              "so they are honest about that, but the quantiles are pooled over rows.",
              "- Stopped followers are dropped (see the count): the fit describes moving "
              "traffic only.", ""]
    return "\n".join(lines)


def plot_headways(tables: HeadwayTables, fits: list[tuple[str, LognormalFit]],
                  out: str | os.PathLike[str]) -> Path:
    """Histogram of log headways with the fitted lognormal, and per-group quantiles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker  # noqa: F401  (bx.yaxis formatter)

    from socialdrive.atomic import atomic_write

    h = tables.headways["headway_s"].to_numpy(dtype=float)
    f = fits[0][1]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.0), gridspec_kw={"width_ratios": [1.1, 1]})
    log_h = np.log(h)
    lo, hi = np.quantile(log_h, [0.001, 0.999])
    shown = log_h[(log_h >= lo) & (log_h <= hi)]
    bins = np.linspace(lo, hi, 50)
    ax.hist(shown, bins=bins, density=True, color="C0", alpha=0.5,
            label=f"NGSIM, 1-s samples (n={len(h)}; 0.1-99.9 % shown)")
    acc = tables.lane_changes["accepted_headway_s"].to_numpy(dtype=float)
    acc = acc[np.isfinite(acc) & (acc > 0)]
    if len(acc):
        ax.hist(np.log(acc), bins=bins[::4], density=True, histtype="step", color="C3", lw=1.5,
                label=f"accepted (lag) gaps at lane changes (n={len(acc)})")
    grid = np.linspace(bins[0], bins[-1], 300)
    mu = np.log(f.median)
    ax.plot(grid, np.exp(-0.5 * ((grid - mu) / f.sigma) ** 2) / (f.sigma * np.sqrt(2 * np.pi)),
            color="k", label=f"lognormal fit: median {f.median:.2f} s, sigma {f.sigma:.2f}")
    ticks = [0.25, 0.5, 1, 2, 4, 8]
    ticks = [t for t in ticks if bins[0] <= np.log(t) <= bins[-1]]
    ax.set_xticks(np.log(ticks), [f"{t:g}" for t in ticks])
    ax.set_xlabel("time headway (s, log scale)")
    ax.set_ylabel("density of log headway")
    ax.set_ylim(0, ax.get_ylim()[1] * 1.35)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    names = [n for n, _ in fits]
    for i, (_, g) in enumerate(fits):
        q = g.quantiles
        bx.plot([i, i], [q[0.05], q[0.95]], color="C0", lw=1)
        bx.plot([i, i], [q[0.25], q[0.75]], color="C0", lw=6, solid_capstyle="butt")
        bx.plot([i - 0.25, i + 0.25], [q[0.5], q[0.5]], color="k", lw=1.5)
    bx.set_yscale("log")
    bx.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    bx.set_yticks([0.25, 0.5, 1, 2, 4, 8], ["0.25", "0.5", "1", "2", "4", "8"])
    bx.set_xticks(range(len(names)), [f"{n} (n={g.n})" for n, g in fits], rotation=40,
                  ha="right", fontsize=6.5)
    bx.set_ylabel("time headway (s)")
    bx.set_title("quantiles: 5-95 % line, 25-75 % bar, median", fontsize=8)
    bx.grid(alpha=0.3, axis="y")
    fig.suptitle("NGSIM US-101 time headways (bumper gap / follower speed)", fontsize=9)
    fig.tight_layout()
    path = atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)
    return path
