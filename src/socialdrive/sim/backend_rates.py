"""Statistical parity of the two backends: outcome rates of many seeded episodes, side by side.

The highway-env backend plays seeds 0..n-1 (`outcome_rates.run_many`); the batch backend draws
its own n scenarios from one seed.  Two rates agree when their 95 % Wilson intervals overlap.

The random policy's generator is seeded with [seed, 1] on both backends, never with the episode
seed itself: `default_rng(s)` is the very stream the env draws its scenario from (Gymnasium seeds
`np_random` with SeedSequence(s) too), and reusing it ties the first actions to the TV's
intention and the initial speeds (measured on the highway backend under `random`: 38 % collisions
in 100 episodes with the shared stream, 54 % in 2000 with independent ones).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim.batch.episodes import run_batch_episodes
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.outcome_rates import run_many, summarise

COMPARED = ("collision", "success", "tv_yielded")


def compare_backends(policy: str, episodes: int, config: Mapping[str, Any] | None = None,
                     seed: int = 0, progress: bool = False,
                     batch_episodes: int | None = None) -> dict[str, Any]:
    """The overall rates of both backends under `policy` and whether each pair agrees:
    `episodes` on highway-env and `batch_episodes` (default: as many) on the batch backend.

    The batch backend's episodes cost a few hundredths of highway-env's: more of them narrow its
    interval, and the two intervals then overlap only when the rates differ by less than
    z (se_highway + se_batch), smaller than with equal counts of fewer highway-env episodes
    (docs/batch-backend.md, "Parity results")."""
    make_policy(policy)  # validates the name
    batch_episodes = episodes if batch_episodes is None else batch_episodes
    highway = summarise(run_many(lambda s: make_policy(policy, seed=np.random.SeedSequence([s, 1])),
                                 range(seed, seed + episodes), config=config, progress=progress))[0]
    batch = summarise(run_batch_episodes(policy, batch_episodes, config=config, seed=seed))[0]
    rows = []
    for rate in COMPARED:
        lo_h, hi_h = highway[f"{rate}_lo"], highway[f"{rate}_hi"]
        lo_b, hi_b = batch[f"{rate}_lo"], batch[f"{rate}_hi"]
        rows.append({"rate": rate, "highway": highway[rate], "highway_lo": lo_h, "highway_hi": hi_h,
                     "batch": batch[rate], "batch_lo": lo_b, "batch_hi": hi_b,
                     "overlap": bool(lo_h <= hi_b and lo_b <= hi_h)})
    return {"policy": policy, "episodes": episodes, "batch_episodes": batch_episodes, "rows": rows,
            "agree": all(r["overlap"] for r in rows)}


def format_markdown(results: list[dict[str, Any]]) -> str:
    lines = ["| policy | rate | highway-env [95 % Wilson] | batch [95 % Wilson] | intervals overlap |",
             "|---|---|---|---|---|"]
    for res in results:
        for r in res["rows"]:
            lines.append(
                f"| {res['policy']} | {r['rate']} | {100 * r['highway']:.1f} % "
                f"[{100 * r['highway_lo']:.1f}, {100 * r['highway_hi']:.1f}] | "
                f"{100 * r['batch']:.1f} % [{100 * r['batch_lo']:.1f}, {100 * r['batch_hi']:.1f}] | "
                f"{'yes' if r['overlap'] else 'NO'} |")
    return "\n".join(lines)
