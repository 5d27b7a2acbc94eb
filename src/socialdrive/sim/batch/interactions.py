"""Labelled interactions from the batch backend: a frames table for the intention model.

One case per episode in which the AV completed its lane change: every simulation frame from the
first to the end of the episode, the TV's true intention as the label, the evidence of
`intent.features.step_features` (AV minus TV, SVO from the two displacements over the frame),
and `lc_frame`, the frame at which the lane change completed.  The columns are those of
`socialdrive.intent.frames_table` (`intent fit --frames` reads it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.intent.features import FEATURES, step_features
from socialdrive.sim.batch import AV, TV
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.batch.simulator import BatchSimulator


def record_interactions(policy: str, episodes: int, config: Mapping[str, Any] | None = None,
                        seed: int = 0) -> pd.DataFrame:
    """The frames table of `episodes` batch episodes under `policy` (lane changes only)."""
    sim = BatchSimulator(episodes, config)
    sim.reset(np.arange(episodes), sample_scenarios(sim.config, np.random.default_rng(seed), episodes))
    sim.record = True
    act = make_batch_policy(policy, seed=np.random.SeedSequence([seed, 1]))
    live = np.ones(episodes, dtype=bool)
    lc_frame = np.full(episodes, -1, dtype=np.int64)
    x_prev = sim.s.x.copy()
    chunks = []
    while live.any():
        sim.step(act(sim))
        for rec in sim.frame_records:
            f = step_features(x_prev[:, AV], rec["x"][:, AV],
                              x_prev[:, TV], rec["x"][:, TV], rec["speed"][:, AV],
                              rec["speed"][:, TV], rec["acc"][:, AV], rec["acc"][:, TV])
            x_prev = rec["x"].copy()
            rows = np.flatnonzero(live)
            chunks.append(pd.DataFrame({"case_id": rows, "frame": rec["frame"][rows],
                                        **{k: f[k][rows] for k in FEATURES}}))
            newly = live & rec["lane_change_completed"] & (lc_frame < 0)
            lc_frame[newly] = rec["frame"][newly]
        live &= ~(sim.terminated() | sim.truncated())
    table = pd.concat(chunks, ignore_index=True)
    table["label"] = np.where(sim.intention[table["case_id"]] == "yielding", 1, 0)
    table["lc_frame"] = lc_frame[table["case_id"]]
    table = table[table["lc_frame"] >= 0]
    return table[["case_id", "frame", "label", *FEATURES, "lc_frame"]].reset_index(drop=True)
