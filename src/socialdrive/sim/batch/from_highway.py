"""Initial conditions of highway-env episodes as a batch scenario (to replay them in lockstep)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from socialdrive.sim.batch.scenario import SCENARIO_KEYS


def scenarios_of(envs: Sequence) -> dict[str, np.ndarray]:
    """The scenario draws of freshly reset `LaneChangeEnv`s (unwrapped or not), with the MOBIL
    timers; the TV keys of a stream (lists of length k) as arrays of shape (n, k)."""
    bases = [e.unwrapped for e in envs]
    out = {k: np.array([b.scenario[k] for b in bases],
                       dtype=object if k == "tv_intention" else float) for k in SCENARIO_KEYS}
    out["fv_timer"] = np.array([b.fv.timer for b in bases], dtype=float)
    timers = [[tv.timer for tv in b.tvs] for b in bases]
    out["tv_timer"] = np.array([t if len(t) > 1 else t[0] for t in timers], dtype=float)
    return out
