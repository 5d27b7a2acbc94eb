"""What the NGSIM US-101 sample says about its mandatory merge: the parameters of the `us101`
preset.

US-101's study segment has an auxiliary lane (NGSIM lane 6) from the Ventura on-ramp (lane 7)
to the Cahuenga off-ramp (lane 8); a vehicle in it that stays on the freeway must merge into
lane 5, the rightmost main lane: the *target lane*.  From the measurements of
:mod:`.headways` and :mod:`.followers` (their rules, unchanged) this module gathers, for one
sample, the p10 / p50 / p90 of:

* ``target_speed_mps``: the speed of every vehicle in the target lane (lane 5) on the sampled
  frames (one per vehicle per second, the headways' instants; stopped vehicles included);
* ``target_headway_s``: the time headways in the target lane (:func:`.headways.measure_headways`
  on lane 5), and their lognormal fit (median, sigma) and p2 in the table's notes;
* ``aux_speed_mps``, ``aux_gap_m``: the speed and bumper gap to the leader in the auxiliary lane
  (lane 6) on the same instants: the merging vehicle and the one ahead of it;
* ``aux_lane_start_m``, ``aux_lane_end_m``: the smallest and largest ``Local_Y`` (front) of a
  lane-6 row (the values are the quantity, the p10/p50/p90 columns all hold it);
  ``merge_before_end_m``: how far before that end the merges (6 -> 5) happen, at their
  lane-change points;
* ``accepted_gap_s``: the accepted (lag) time gap at every lane change into a main lane
  (:mod:`.headways`'s ``accepted_headway_s``: the new follower's bumper gap over its speed);
  ``accepted_gap_merge_s``: the same for the merges (6 -> 5) only;
* ``follower_braking_dv_mps2``: the new follower's strongest braking over the 5-s response
  window from the **speed derivative**, :mod:`.followers`' ``a_min_dv_mps2`` (the central
  difference ``np.gradient`` of ``v_Vel``, smoothed by the 5-frame moving average; not the
  clipped ``v_Acc`` column);
* ``onset_delay_s``: the new follower's braking onset after the lane-change point
  (:mod:`.followers`' ``onset_delay_s``, over the lane changes with an onset).

:func:`parameter_table` returns them as one table; :func:`table_markdown` writes it, with, given
a scenario config, the preset's value beside each quantity (``PRESET_KEYS``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.ngsim.lanes import find_lane_changes
from socialdrive.ngsim.store import TrajectoryStore
from socialdrive.studies.calibration import followers as fl
from socialdrive.studies.calibration import headways as hw

TARGET_LANE = 5  # NGSIM's rightmost main lane (1 = leftmost)
AUX_LANE = 6  # the auxiliary lane between the on-ramp (7) and the off-ramp (8)

#: quantity -> (what it is, the column or derivative it is computed from)
QUANTITIES: dict[str, tuple[str, str]] = {
    "target_speed_mps": ("speed in the target lane (lane 5), one per vehicle per s",
                         "v_Vel"),
    "target_headway_s": ("time headway in the target lane (bumper gap / follower speed)",
                         "Local_Y, v_Length, v_Vel, Preceding"),
    "aux_speed_mps": ("speed in the auxiliary lane (lane 6), one per vehicle per s", "v_Vel"),
    "aux_gap_m": ("bumper gap to the leader in the auxiliary lane",
                  "Local_Y, v_Length, Preceding"),
    "aux_lane_start_m": ("auxiliary lane's first Local_Y (front) seen", "Local_Y, Lane_ID"),
    "aux_lane_end_m": ("auxiliary lane's last Local_Y (front) seen", "Local_Y, Lane_ID"),
    "merge_before_end_m": ("merge (6 -> 5) lane-change point before the auxiliary lane's end",
                           "Local_Y, Lane_ID"),
    "merge_speed_mps": ("merging vehicle's speed at its lane-change point (6 -> 5)", "v_Vel"),
    "accepted_gap_s": ("accepted (lag) time gap, every lane change into lanes 1-5",
                       "Local_Y, v_Length, v_Vel"),
    "accepted_gap_merge_s": ("accepted (lag) time gap, merges 6 -> 5 only",
                             "Local_Y, v_Length, v_Vel"),
    "follower_braking_dv_mps2": ("new follower's strongest braking, 5 s from the lane-change "
                                 "point", "d v_Vel / dt (np.gradient, 5-frame moving average)"),
    "onset_delay_s": ("new follower's braking onset after the lane-change point",
                      "v_Acc, 5-frame moving average (followers.py's onset rule)"),
}

#: the preset's config key(s) set from each quantity (the table's `preset` column)
PRESET_KEYS: dict[str, tuple[str, ...]] = {
    "target_speed_mps": ("tv_speed",),
    "target_headway_s": ("tv_headway_median", "tv_headway_sigma", "tv_headway_min"),
    "aux_speed_mps": ("av_speed", "fv_speed"),
    "aux_gap_m": ("fv_gap",),
    "aux_lane_end_m": ("av_lane_end",),
    "merge_speed_mps": ("av_target_speeds",),
    "follower_braking_dv_mps2": ("tv_max_decel",),
    "onset_delay_s": ("tv_reaction_time",),
}

#: the preset's keys the sample does not set, and why (the markdown's second table)
NOT_FROM_THE_SAMPLE: dict[str, str] = {
    "tv_gap": "TV 0's centre behind the AV at the start: uniform over one stream spacing at the "
              "medians (5 m + 1.42 s x 14 m/s), the AV anywhere beside the stream",
    "tv_count": "the config's largest stream (8): about 200 m of target lane at the medians",
    "av_x": "far enough down the road that the whole stream starts on it",
    "tv_passer_max_decel": "the sample holds no passing follower: the assertive passers' 2.5 "
                           "kept, an axis to map, not a calibrated value",
    "tv_passer_delayed_leader": "as above (assertive passers)",
    "p_yield": "the default (the paper's NGSIM share); this sample cannot say",
    "duration": "the lane end at about 15 s, and as long again to wait there",
}

COLUMNS = ("quantity", "description", "source", "n", "p10", "p50", "p90")


def _row(name: str, x) -> dict[str, Any]:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    desc, source = QUANTITIES[name]
    p = np.percentile(x, [10, 50, 90]) if len(x) else [np.nan] * 3
    return {"quantity": name, "description": desc, "source": source, "n": len(x),
            "p10": float(p[0]), "p50": float(p[1]), "p90": float(p[2])}


def lane_samples(store: TrajectoryStore, lane: int, sample_frames: int = 10) -> np.ndarray:
    """Store rows in `lane` on the sampled frames (frame a multiple of `sample_frames`)."""
    return np.flatnonzero((store["lane"] == lane) & (store["frame"] % sample_frames == 0))


def parameter_table(store: TrajectoryStore) -> tuple[pd.DataFrame, dict[str, float]]:
    """The quantiles of the module docstring's quantities, and the notes: the target lane's
    lognormal headway fit (``headway_median_s``, ``headway_sigma``, ``headway_p2_s``) and the
    counts (``merges``, ``lane_changes``, ``followers``)."""
    target = hw.measure_headways(store, hw.HeadwayRule(lanes=(TARGET_LANE,)))
    aux = hw.measure_headways(store, hw.HeadwayRule(lanes=(AUX_LANE,)))
    main = hw.measure_headways(store)
    follow = fl.measure_followers(store).followers
    y, v = store["y"], store["v"]
    in_aux = store["lane"] == AUX_LANE
    start, end = float(y[in_aux].min()), float(y[in_aux].max())
    merges = [c for c in find_lane_changes(store["lane"], store["segment"])
              if c.from_lane == AUX_LANE and c.to_lane == TARGET_LANE]
    lc = main.lane_changes
    merge_lc = lc[(lc["from_lane"] == AUX_LANE) & (lc["to_lane"] == TARGET_LANE)]
    accepted = lc.loc[lc["accepted_headway_s"] > 0, "accepted_headway_s"]
    rows = [
        _row("target_speed_mps", v[lane_samples(store, TARGET_LANE)]),
        _row("target_headway_s", target.headways["headway_s"]),
        _row("aux_speed_mps", v[lane_samples(store, AUX_LANE)]),
        _row("aux_gap_m", aux.headways["gap_m"]),
        _row("aux_lane_start_m", [start]),
        _row("aux_lane_end_m", [end]),
        _row("merge_before_end_m", [end - float(y[c.row]) for c in merges]),
        _row("merge_speed_mps", [float(v[c.row]) for c in merges]),
        _row("accepted_gap_s", accepted),
        _row("accepted_gap_merge_s", merge_lc.loc[merge_lc["accepted_headway_s"] > 0,
                                                  "accepted_headway_s"]),
        _row("follower_braking_dv_mps2", follow["a_min_dv_mps2"]),
        _row("onset_delay_s", follow["onset_delay_s"]),
    ]
    fit = hw.fit_lognormal(target.headways["headway_s"].to_numpy(),
                           hw._vehicle_labels(target.headways), quantiles=(0.02,), n_boot=200)
    notes = {"headway_median_s": fit.median, "headway_sigma": fit.sigma,
             "headway_p2_s": fit.quantiles[0.02], "merges": len(merges),
             "lane_changes": int(len(accepted)), "followers": int(len(follow)),
             "onsets": int(follow["onset"].sum())}
    return pd.DataFrame(rows, columns=list(COLUMNS)), notes


def _shown(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def preset_values(table: pd.DataFrame, config: Mapping[str, Any] | None) -> list[str]:
    """The `preset` column: ``key = value`` of each quantity's keys in `config` ("" without)."""
    if config is None:
        return [""] * len(table)
    out = []
    for q in table["quantity"]:
        if q == "aux_lane_end_m" and config["av_lane_end"] is not None:
            out.append(f"`av_lane_end` - `av_x` = {_shown(config['av_lane_end'] - config['av_x'])}"
                       " m (lane 6's last minus first Local_Y)")
        else:
            out.append("; ".join(f"`{k}` = {_shown(config[k])}" for k in PRESET_KEYS.get(q, ())))
    return out


def table_markdown(table: pd.DataFrame, notes: Mapping[str, float], header: str,
                   config: Mapping[str, Any] | None = None, preset: str = "us101") -> str:
    """us101_parameters.md: provenance, the quantiles and (given `config`) the preset's keys."""
    lines = ["# US-101's merge in NGSIM: the parameters of the `us101` preset", "", "```",
             header.rstrip(), "```", "",
             f"Target lane: NGSIM lane {TARGET_LANE}; auxiliary lane: {AUX_LANE}. "
             f"{notes['merges']} merges ({AUX_LANE} -> {TARGET_LANE}); {notes['lane_changes']} "
             f"lane changes into lanes 1-5 with an accepted gap; {notes['followers']} new "
             f"followers measured ({notes['onsets']} with a braking onset). Target-lane "
             f"headways, lognormal fit: median {notes['headway_median_s']:.2f} s, sigma "
             f"{notes['headway_sigma']:.3f}, p2 {notes['headway_p2_s']:.2f} s.", "",
             f"| quantity | what | computed from | n | p10 | p50 | p90 | `{preset}` |",
             "|---|---|---|---:|---:|---:|---:|---|"]
    for row, value in zip(table.itertuples(index=False), preset_values(table, config),
                          strict=True):
        lines.append(f"| {row.quantity} | {row.description} | {row.source} | {row.n} | "
                     f"{row.p10:.2f} | {row.p50:.2f} | {row.p90:.2f} | {value} |")
    lines.append("")
    if config is not None:
        lines += [f"Keys of `{preset}` the sample does not set:", "",
                  "| key | value | why |", "|---|---|---|"]
        lines += [f"| `{k}` | {_shown(config[k])} | {why} |"
                  for k, why in NOT_FROM_THE_SAMPLE.items()]
        lines.append("")
    return "\n".join(lines)
