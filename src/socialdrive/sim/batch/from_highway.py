"""Initial conditions of highway-env episodes as a batch scenario (to replay them in lockstep)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from socialdrive.sim.batch.scenario import SCENARIO_KEYS


def scenarios_of(envs: Sequence) -> dict[str, np.ndarray]:
    """The scenario draws of freshly reset `LaneChangeEnv`s (unwrapped or not), with the MOBIL timers."""
    bases = [e.unwrapped for e in envs]
    out = {k: np.array([b.scenario[k] for b in bases],
                       dtype=object if k == "tv_intention" else float) for k in SCENARIO_KEYS}
    out["fv_timer"] = np.array([b.fv.timer for b in bases], dtype=float)
    out["tv_timer"] = np.array([b.tv.timer for b in bases], dtype=float)
    return out
