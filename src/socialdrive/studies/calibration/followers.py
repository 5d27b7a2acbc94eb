"""The new follower's response to a lane change in NGSIM.

For every lane change of the stable-run rule (:mod:`.lanes`) **into a main lane** (1-5, from
any lane, so merges from the on-ramp's lane 6 count) with a vehicle behind the changer in the
target lane at the lane-change point, one row of what the new follower did:

* ``gap_m``: bumper gap at the lane-change point, the follower's front to the changer's rear
  (``y_changer - length_changer - y_follower``; negative when they overlap);
  ``time_gap_s = gap_m / v_follower``.
* ``dv_mps``: follower's speed minus the changer's, at the lane-change point.
* ``a_min_mps2``: the follower's minimum *smoothed* acceleration over the response window
  (``response_frames`` = 50 frames, 5 s, from the lane-change point): its strongest braking.
  ``a_min_raw_mps2``: the same on NGSIM's raw ``v_Acc``, which the sample clips at
  +-11.2 ft/s^2 (3.41 m/s^2; 3 % of its rows sit at -3.41); ``a_min_dv_mps2``: the same on
  the smoothed central difference of ``v_Vel`` (not clipped, noisier), a cross-check.
* ``a_ref_mps2``: the follower's mean smoothed acceleration over the second before the
  lane-change point (``ref_frames`` = 10).
* ``onset_delay_s``: time from the lane-change point to the **onset of braking**, the first
  frame of the response window where the smoothed acceleration is below
  ``min(a_ref, 0) - onset_drop_mps2`` (0.5 m/s^2): a follower that was cruising must brake
  harder than -0.5 m/s^2, one that was already braking must brake 0.5 m/s^2 harder than
  before.  Empty (NaN) when there is no onset in the window (``onset`` False).

**Smoothing.**  NGSIM's ``v_Acc`` is noisy (it is a differentiated, smoothed position and jumps
by several m/s^2 between frames).  It is smoothed by a centred moving average over
``smooth_frames`` = 5 frames (0.5 s); the window shrinks at the ends of the series, and the
series always extends ``smooth_frames // 2`` frames beyond the windows used, so no value in a
window is a shrunk average.

**Follower.**  The nearest vehicle behind the changer's front in the target lane at the
lane-change point.  The lane change is kept when the follower is seen, in the target lane and
in one gap-free segment, on every frame from ``ref_frames`` (plus the smoothing margin) before
the lane-change point to ``response_frames`` (plus margin) after; otherwise it is counted with
its reason in the rejection table.

**Label.**  ``label`` is that of the conflict case (:mod:`.cases`) with the same changer and
lane-change frame whose conflicting vehicle is this follower, else empty (unlabelled).

The start of the changer's lateral move is not used: the store does not keep ``Local_X``, and
NGSIM's lateral position wanders by a fraction of a lane within a lane, so a start defined by
a lateral-speed threshold is not robust on the sample.  The case window's initiation (30
frames before the lane-change point, the paper's) is given as ``onset_from_initiation_s``
(``onset_delay_s + 3``) for a reader who wants the delay from there.

:func:`measure_response` is the measurement over plain arrays (one changer, one follower), so a
simulator log can be measured by the same rule; :func:`plot_followers` draws the distributions
of one table, with an optional second one (the simulator's) overlaid.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.features.frames import CASE_HALF_WINDOW_FRAMES, FRAME_DT_S
from socialdrive.ngsim.cases import CaseRule, extract_cases
from socialdrive.ngsim.lanes import find_lane_changes
from socialdrive.ngsim.store import TrajectoryStore

#: The measured quantities (columns of the followers table), in the figure's order.
QUANTITIES: tuple[str, ...] = ("gap_m", "time_gap_s", "dv_mps", "a_min_mps2", "onset_delay_s")

FOLLOWER_COLUMNS: tuple[str, ...] = (
    "recording", "ego_id", "follower_id", "lc_frame", "from_lane", "to_lane", "ego_class",
    "follower_class", "label", "ego_v_mps", "follower_v_mps", *QUANTITIES[:3], "a_ref_mps2",
    "a_min_mps2", "a_min_raw_mps2", "a_min_dv_mps2", "onset", "onset_delay_s", "onset_from_initiation_s",
)
#: The quantities of the summary table (the figure's and the speed-derived braking).
SUMMARY_QUANTITIES: tuple[str, ...] = (*QUANTITIES, "a_min_dv_mps2")
REJECT_COLUMNS: tuple[str, ...] = ("recording", "ego_id", "lc_frame", "to_lane", "reason")

R_NOT_MAIN = "target lane outside 1-5"
R_NO_FOLLOWER = "no vehicle behind in target lane"
R_FOLLOWER_WINDOW = "follower not seen in the target lane over the window"

UNITS: dict[str, str] = {
    "gap_m": "accepted bumper gap (m)", "time_gap_s": "accepted time gap (s)",
    "dv_mps": "follower speed - changer speed (m/s)",
    "a_min_mps2": "follower's min. acceleration, 5 s (m/s²)",
    "onset_delay_s": "braking onset after lane-change point (s)",
}


@dataclass(frozen=True)
class FollowerRule:
    """Windows and thresholds of the measurement (frames of 0.1 s; see the module docstring)."""

    response_frames: int = 50
    ref_frames: int = 10
    smooth_frames: int = 5
    onset_drop_mps2: float = 0.5
    main_lanes: frozenset[int] = frozenset({1, 2, 3, 4, 5})

    def __post_init__(self) -> None:
        if (self.response_frames < 1 or self.ref_frames < 1 or self.smooth_frames < 1
                or self.smooth_frames % 2 == 0 or not self.onset_drop_mps2 >= 0):
            raise ValueError(f"bad follower rule {self}: response_frames, ref_frames >= 1, "
                             "smooth_frames odd >= 1, onset_drop_mps2 >= 0 required")

    @property
    def margin(self) -> int:
        return self.smooth_frames // 2

    @property
    def before(self) -> int:
        """Frames needed before the lane-change point (reference window + margin)."""
        return self.ref_frames + self.margin

    @property
    def after(self) -> int:
        """Frames needed after the lane-change point (response window + margin)."""
        return self.response_frames + self.margin


def moving_average(a: np.ndarray, frames: int) -> np.ndarray:
    """Centred moving average over ``frames`` (odd) samples; shrinks at the series' ends."""
    a = np.asarray(a, dtype=np.float64)
    half = frames // 2
    csum = np.r_[0.0, np.cumsum(a)]
    i = np.arange(len(a))
    lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, len(a))
    return (csum[hi] - csum[lo]) / (hi - lo)


def measure_response(
    *, changer_y: float, changer_length: float, changer_v: float, follower_y: float,
    follower_v: float, follower_a: np.ndarray, lc_index: int, rule: FollowerRule | None = None,
    dt: float = FRAME_DT_S, follower_speeds: np.ndarray | None = None,
) -> dict[str, float | bool]:
    """The follower's response measured on one series (the module docstring's rule).

    Args:
        changer_y, changer_length, changer_v: changer's front position (m), length (m) and speed
            (m/s) at the lane-change point.
        follower_y, follower_v: follower's front position and speed there.
        follower_a: follower's raw acceleration (m/s^2) on consecutive frames, covering
            ``rule.before`` frames before ``lc_index`` and ``rule.after`` from it.
        lc_index: index of the lane-change point in ``follower_a``.
        follower_speeds: the follower's speed on the same frames, for ``a_min_dv_mps2`` (the
            minimum of the smoothed central difference of the speed; NaN without it).

    Raises:
        ValueError: ``follower_a`` does not cover the windows.
    """
    rule = rule or FollowerRule()
    a = np.asarray(follower_a, dtype=np.float64)
    if lc_index - rule.before < 0 or lc_index + rule.after >= len(a):
        raise ValueError(f"follower series of {len(a)} frames does not cover {rule.before} "
                         f"frames before index {lc_index} and {rule.after} from it")
    smooth = moving_average(a, rule.smooth_frames)
    a_ref = float(smooth[lc_index - rule.ref_frames:lc_index].mean())
    window = slice(lc_index, lc_index + rule.response_frames + 1)
    below = np.flatnonzero(smooth[window] < min(a_ref, 0.0) - rule.onset_drop_mps2)
    gap = changer_y - changer_length - follower_y
    a_min_dv = float("nan")
    if follower_speeds is not None:
        dv_dt = np.gradient(np.asarray(follower_speeds, dtype=np.float64), dt)
        a_min_dv = float(moving_average(dv_dt, rule.smooth_frames)[window].min())
    delay = float(below[0] * dt) if len(below) else float("nan")
    return {
        "ego_v_mps": changer_v, "follower_v_mps": follower_v, "gap_m": gap,
        "time_gap_s": gap / follower_v if follower_v > 0 else float("nan"),
        "dv_mps": follower_v - changer_v, "a_ref_mps2": a_ref,
        "a_min_mps2": float(smooth[window].min()), "a_min_raw_mps2": float(a[window].min()),
        "a_min_dv_mps2": a_min_dv,
        "onset": bool(len(below)), "onset_delay_s": delay,
        "onset_from_initiation_s": delay + CASE_HALF_WINDOW_FRAMES * dt,
    }


def tv_role(j: int) -> str:
    """The frame log's column prefix of TV j (``LaneChangeEnv.trace_names``): tv, tv1, tv2, ..."""
    return "tv" if j == 0 else f"tv{j}"


def new_follower(log: pd.DataFrame, lc_index: int) -> int | None:
    """The TV j the AV cuts in front of at the lane-change frame ``lc_index`` of a simulator
    frame log (one TV or a stream: the columns ``tv_*``, ``tv1_*``, ...): the nearest vehicle
    behind the AV (centres, the NGSIM rule's "behind the changer's front" for equal lengths) in
    the AV's lane at that frame, among the FV and the TVs (the first in road order on ties, as
    the env's ``follower_intention``).  None when no vehicle is behind it there, or when that
    vehicle is the FV (the new follower is no TV)."""
    if not 0 <= lc_index < len(log):
        return None
    row = log.iloc[lc_index]
    av_x, lane = float(row["av_x"]), row["av_lane"]
    roles = ["fv"]
    while f"{tv_role(len(roles) - 1)}_x" in log.columns:
        roles.append(tv_role(len(roles) - 1))
    behind = [(float(row[f"{r}_x"]), -i, i) for i, r in enumerate(roles)
              if float(row[f"{r}_x"]) < av_x and row[f"{r}_lane"] == lane]
    if not behind:
        return None
    nearest = max(behind)[2]  # the largest x; on ties the first in road order
    return None if nearest == 0 else nearest - 1


def measure_log(log: pd.DataFrame, lc_index: int, vehicle_length: float,
                rule: FollowerRule | None = None, tv: int = 0) -> dict[str, float | bool] | None:
    """The same measurement on a simulator frame log (one row per 0.1-s frame, the columns
    ``av_x, av_speed`` and TV ``tv``'s ``_x, _speed, _acc`` of ``LaneChangeEnv.frame_log()``:
    ``tv_*`` for TV 0, ``tv1_*`` for TV 1, ...; centre positions, both vehicles
    ``vehicle_length`` long).  None when the TV is not behind the AV at the lane-change frame
    ``lc_index`` (it is not the new follower; which TV is: `new_follower`) or the log ends
    before the response window does.  A lane change sooner than ``rule.before`` frames after
    the episode's start (the simulator's AV may change lane at once) takes the TV's
    acceleration before the start as that of the first frame."""
    rule = rule or FollowerRule()
    if not 0 <= lc_index < len(log) or lc_index + rule.after >= len(log):
        return None
    role = tv_role(tv)
    pad = max(rule.before - lc_index, 0)
    acc = log[f"{role}_acc"].to_numpy(dtype=np.float64)
    acc = np.r_[np.full(pad, acc[0]), acc]
    speeds = log[f"{role}_speed"].to_numpy(dtype=np.float64)
    speeds = np.r_[speeds[0] - acc[0] * FRAME_DT_S * np.arange(pad, 0, -1), speeds]
    av_x, tv_x = float(log["av_x"].iloc[lc_index]), float(log[f"{role}_x"].iloc[lc_index])
    if tv_x >= av_x:
        return None
    half = vehicle_length / 2
    return measure_response(
        changer_y=av_x + half, changer_length=vehicle_length,
        changer_v=float(log["av_speed"].iloc[lc_index]), follower_y=tv_x + half,
        follower_v=float(log[f"{role}_speed"].iloc[lc_index]),
        follower_a=acc, lc_index=lc_index + pad, rule=rule, follower_speeds=speeds)


@dataclass
class FollowerTables:
    """One row per measured lane change, and the lane changes not measured (with reason)."""

    followers: pd.DataFrame
    rejected: pd.DataFrame


def follower_row(store: TrajectoryStore, r_lc: int, to_lane: int) -> int | None:
    """Store row of the new follower of the lane change at row ``r_lc``: the nearest vehicle
    behind the changer's front in ``to_lane`` at that frame (None: no vehicle behind)."""
    rec, frame = int(store["recording"][r_lc]), int(store["frame"][r_lc])
    rows = store.rows_at(rec, frame)
    rows = rows[(store["lane"][rows] == to_lane) & (store["y"][rows] < store["y"][r_lc])]
    return int(rows[np.argmax(store["y"][rows])]) if len(rows) else None


def _follower_span(store: TrajectoryStore, r_f: int, to_lane: int, rule: FollowerRule
                   ) -> slice | None:
    """Store rows of the follower from ``rule.before`` before to ``rule.after`` after, when it
    is seen in the target lane on every one of those frames, in one segment."""
    rec, vid = int(store["recording"][r_f]), int(store["vehicle_id"][r_f])
    lo, hi = store.vehicle_rows(rec, vid)
    first, last = r_f - rule.before, r_f + rule.after
    if first < lo or last >= hi:
        return None
    span = slice(first, last + 1)
    frames = store["frame"][span]
    if (frames[-1] - frames[0] != last - first or store["segment"][first] != store["segment"][last]
            or not np.all(store["lane"][span] == to_lane)):
        return None
    return span


def measure_followers(store: TrajectoryStore, rule: FollowerRule | None = None,
                      case_rule: CaseRule | None = None) -> FollowerTables:
    """The follower's response to every lane change into a main lane of a store."""
    rule = rule or FollowerRule()
    cases = extract_cases(store, case_rule).cases
    labels = {(int(r.recording), int(r.ego_id), int(r.lc_frame), int(r.conflict_id)): r.label
              for r in cases.itertuples(index=False)}
    lc_rule = (case_rule or CaseRule()).lane_change
    rows, rejected = [], []
    y, v, length = store["y"], store["v"], store["length"]
    for change in find_lane_changes(store["lane"], store["segment"], lc_rule):
        r = change.row
        recording = int(store.recordings[int(store["recording"][r])])
        base = {"recording": recording, "ego_id": int(store["vehicle_id"][r]),
                "lc_frame": int(store["frame"][r]), "to_lane": change.to_lane}
        reason = ""
        r_f = None
        if change.to_lane not in rule.main_lanes:
            reason = R_NOT_MAIN
        elif (r_f := follower_row(store, r, change.to_lane)) is None:
            reason = R_NO_FOLLOWER
        elif (span := _follower_span(store, r_f, change.to_lane, rule)) is None:
            reason = R_FOLLOWER_WINDOW
        if reason or r_f is None:
            rejected.append({**base, "reason": reason})
            continue
        follower_id = int(store["vehicle_id"][r_f])
        m = measure_response(
            changer_y=float(y[r]), changer_length=float(length[r]), changer_v=float(v[r]),
            follower_y=float(y[r_f]), follower_v=float(v[r_f]), follower_a=store["a"][span],
            lc_index=rule.before, rule=rule, follower_speeds=store["v"][span])
        rows.append({**base, "follower_id": follower_id, "from_lane": change.from_lane,
                     "ego_class": int(store["v_class"][r]),
                     "follower_class": int(store["v_class"][r_f]),
                     "label": labels.get((recording, base["ego_id"], base["lc_frame"],
                                          follower_id), ""), **m})
    followers = pd.DataFrame(rows, columns=list(FOLLOWER_COLUMNS))
    return FollowerTables(followers=followers,
                          rejected=pd.DataFrame(rejected, columns=list(REJECT_COLUMNS)))


def background_sample(store: TrajectoryStore, rule: FollowerRule | None = None,
                      stride: int = 20) -> pd.DataFrame:
    """The braking measures with no lane change: every vehicle, every ``stride``-th frame
    whose whole window (as for a follower) stays in one main lane and one segment, measured
    as if a lane change happened there.  The base rate against which a follower's onset and
    strongest braking are read (columns ``vehicle_id, frame, a_ref_mps2, a_min_mps2,
    a_min_dv_mps2, onset, onset_delay_s``)."""
    rule = rule or FollowerRule()
    lane, seg, frame = store["lane"], store["segment"], store["frame"]
    rows = []
    for rec, vid in store.vehicle_ids():
        lo, hi = store.vehicle_rows(rec, vid)
        for i in range(lo + rule.before, hi - rule.after, stride):
            span = slice(i - rule.before, i + rule.after + 1)
            if (int(lane[i]) not in rule.main_lanes or np.any(lane[span] != lane[i])
                    or seg[span.start] != seg[span.stop - 1]):
                continue
            m = measure_response(changer_y=0.0, changer_length=0.0, changer_v=0.0,
                                 follower_y=0.0, follower_v=float(store["v"][i]),
                                 follower_a=store["a"][span], lc_index=rule.before, rule=rule,
                                 follower_speeds=store["v"][span])
            rows.append({"vehicle_id": vid, "frame": int(frame[i]),
                         **{k: m[k] for k in ("a_ref_mps2", "a_min_mps2", "a_min_dv_mps2",
                                              "onset", "onset_delay_s")}})
    return pd.DataFrame(rows, columns=["vehicle_id", "frame", "a_ref_mps2", "a_min_mps2",
                                       "a_min_dv_mps2", "onset", "onset_delay_s"])


def summary_table(followers: pd.DataFrame) -> pd.DataFrame:
    """Per quantity and group (all, then each label present): n, median, 10th/90th pct."""
    groups: list[tuple[str, pd.DataFrame]] = [("all", followers)]
    labelled = followers[followers["label"].fillna("").astype(str) != ""]
    groups += [("labelled", labelled)]
    groups += [(str(k), g) for k, g in labelled.groupby("label")]
    groups += [("unlabelled", followers[followers["label"].fillna("").astype(str) == ""])]
    out = []
    for name, g in groups:
        for q in SUMMARY_QUANTITIES:
            x = g[q].dropna().to_numpy(dtype=float)
            out.append({"group": name, "quantity": q, "n": len(x),
                        "p10": np.percentile(x, 10) if len(x) else np.nan,
                        "median": np.median(x) if len(x) else np.nan,
                        "p90": np.percentile(x, 90) if len(x) else np.nan})
    return pd.DataFrame(out)


def onset_sensitivity(store: TrajectoryStore, drops: tuple[float, ...] = (0.5, 1.0, 1.5)
                      ) -> pd.DataFrame:
    """Onsets found and their median delay for other ``onset_drop_mps2`` thresholds."""
    out = []
    for drop in drops:
        f = measure_followers(store, FollowerRule(onset_drop_mps2=drop)).followers
        out.append({"onset_drop_mps2": drop, "measured": len(f), "onsets": int(f["onset"].sum()),
                    "median_delay_s": float(f["onset_delay_s"].median())})
    return pd.DataFrame(out)


def summary_markdown(tables: FollowerTables, header: str,
                     sensitivity: pd.DataFrame | None = None,
                     other: pd.DataFrame | None = None, other_name: str = "sim",
                     background: pd.DataFrame | None = None,
                     others: Sequence[tuple[str, pd.DataFrame, str]] | None = None) -> str:
    """followers.md: provenance, counts, the percentile table, the rules (and, given, the
    onset threshold's sensitivity and a second sample's percentiles; or, with ``others``,
    (label, table, description) of several samples, one column each)."""
    f, rej = tables.followers, tables.rejected
    lab = f["label"].fillna("").astype(str)
    r = FollowerRule()
    lines = ["# The new follower's response to a lane change (NGSIM)", "", "```",
             header.rstrip(), "```", "",
             f"Lane changes found: {len(f) + len(rej)}; measured: {len(f)} "
             f"(labelled cases among them: {int((lab != '').sum())}, "
             + ", ".join(f"{k} {n}" for k, n in lab[lab != ""].value_counts().items())
             + f"; unlabelled: {int((lab == '').sum())}).", ""]
    lines += [f"- not measured, {reason}: {n}" for reason, n in rej["reason"].value_counts().items()]
    lines += [f"- measured without braking onset within {r.response_frames * FRAME_DT_S:g} s: "
              f"{int((~f['onset'].astype(bool)).sum())} of {len(f)}", "",
              "| group | quantity | n | p10 | median | p90 |", "|---|---|---:|---:|---:|---:|"]
    for row in summary_table(f).itertuples(index=False):
        lines.append(f"| {row.group} | {row.quantity} | {row.n} | {row.p10:.2f} | "
                     f"{row.median:.2f} | {row.p90:.2f} |")
    lines += ["", f"Rules (socialdrive.studies.calibration.followers): v_Acc smoothed by a centred "
              f"{r.smooth_frames}-frame moving average; reference = mean over the "
              f"{r.ref_frames} frames before the lane-change point; response window "
              f"{r.response_frames} frames from it; onset = first frame below "
              f"min(reference, 0) - {r.onset_drop_mps2} m/s^2. onset_delay_s is over the "
              "lane changes with an onset.", ""]
    if sensitivity is not None:
        lines += ["Onset threshold sensitivity (drop below min(reference, 0)):", "",
                  "| drop (m/s^2) | measured | onsets | median delay (s) |",
                  "|---:|---:|---:|---:|"]
        lines += [f"| {r.onset_drop_mps2:g} | {r.measured} | {r.onsets} | "
                  f"{r.median_delay_s:.2f} |" for r in sensitivity.itertuples(index=False)]
        lines.append("")
    if background is not None:
        b = background
        lines += ["Background (no lane change: every vehicle's every 20th frame whose window "
                  "stays in one main lane, measured by the same rule):", "",
                  "| n | onsets | median delay (s) | a_min p10 | a_min median | a_min p90 |",
                  "|---:|---:|---:|---:|---:|---:|",
                  f"| {len(b)} | {b['onset'].mean():.0%} | {b['onset_delay_s'].median():.2f} | "
                  f"{b['a_min_mps2'].quantile(0.1):.2f} | {b['a_min_mps2'].median():.2f} | "
                  f"{b['a_min_mps2'].quantile(0.9):.2f} |", ""]
    if other is not None:
        lines += [f"Second sample ({other_name}), same rule: {len(other)} lane changes with the "
                  "TV behind the AV at the lane-change frame.", "",
                  "| quantity | n | p10 | median | p90 |", "|---|---:|---:|---:|---:|"]
        for row in summary_table(other.assign(label="")).query("group == 'all'").itertuples():
            lines.append(f"| {row.quantity} | {row.n} | {row.p10:.2f} | {row.median:.2f} | "
                         f"{row.p90:.2f} |")
        lines.append("")
    if others:
        lines += others_markdown(others)
    return "\n".join(lines)


def others_markdown(others: Sequence[tuple[str, pd.DataFrame, str]]) -> list[str]:
    """Lines of followers.md for several simulator samples: what each is, then per quantity
    one column per sample, ``median [p10, p90] (n)``."""
    lines = ["Simulator samples, same rule (lane changes with the TV behind the AV at the "
             "lane-change frame):", ""]
    lines += [f"- {name}: {len(t)} lane changes; {desc}" for name, t, desc in others]
    lines += ["", "| quantity | " + " | ".join(name for name, _, _ in others) + " |",
              "|---|" + "---|" * len(others)]
    tables = [summary_table(t.assign(label="")).query("group == 'all'").set_index("quantity")
              for _, t, _ in others]
    for q in SUMMARY_QUANTITIES:
        cells = []
        for tab in tables:
            r = tab.loc[q]
            cells.append(f"{r['median']:.2f} [{r['p10']:.2f}, {r['p90']:.2f}] ({int(r['n'])})"
                         if r["n"] else "- (0)")
        lines.append(f"| {q} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


#: Colours of the overlaid samples (the first is the default ``sim``'s).
OTHER_COLORS: tuple[str, ...] = ("C3", "C2", "C4", "C1", "C5", "C6", "C8", "C9")


def plot_followers(followers: pd.DataFrame, out: str | os.PathLike[str], *,
                   other: pd.DataFrame | None = None, names: tuple[str, str] = ("NGSIM", "sim"),
                   background: pd.DataFrame | None = None,
                   others: Sequence[tuple[str, pd.DataFrame]] | None = None) -> Path:
    """ECDFs of each quantity of ``followers`` (and of ``other``, same columns, overlaid, or of
    each (name, table) of ``others``; and of ``background``'s braking measures, dashed, where
    it has the column)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from socialdrive.atomic import atomic_write

    tables = [(names[0], followers, "C0")]
    samples = [(names[1], other)] if other is not None else []
    samples += list(others or [])
    for i, (name, t) in enumerate(samples):
        missing = set(QUANTITIES) - set(t.columns)
        if missing:
            raise ValueError(f"second sample {name!r} lacks column(s) {sorted(missing)}")
        tables.append((name, t, OTHER_COLORS[i % len(OTHER_COLORS)]))
    fig, axes = plt.subplots(1, len(QUANTITIES), figsize=(3.2 * len(QUANTITIES), 3.0))
    for ax, q in zip(axes, QUANTITIES, strict=True):
        for name, t, color in tables:
            x = np.sort(t[q].dropna().to_numpy(dtype=float))
            if len(x):
                # n: the sample's lane changes (a panel may measure fewer: no braking onset)
                ax.step(x, np.arange(1, len(x) + 1) / len(x), where="post", color=color,
                        label=f"{name} (n={len(t)})")
                if "label" in t.columns and name == names[0]:
                    lab = t.loc[t[q].notna(), "label"].fillna("").astype(str)
                    sel = t.loc[t[q].notna() & (t["label"].fillna("") != ""), q]
                    ax.plot(sel, np.full(len(sel), 0.02), "|", color="k", ms=8,
                            label=f"labelled cases (n={int((lab != '').sum())})")
        if background is not None and q in background.columns:
            x = np.sort(background[q].dropna().to_numpy(dtype=float))
            ax.step(x, np.arange(1, len(x) + 1) / len(x), where="post", color="0.5", ls="--",
                    label="NGSIM, no lane change (background)")
        ax.set_xlabel(UNITS[q], fontsize=8)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("ECDF")
    handles = {h.get_label(): h for ax in axes for h in ax.get_lines()}
    axes[0].legend(handles.values(), handles.keys(), fontsize=6, loc="lower right")
    fig.suptitle("New follower's response after a lane change", fontsize=9)
    fig.tight_layout()
    path = atomic_write(out, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)
    return path
