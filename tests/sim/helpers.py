"""Helpers shared by the simulator tests."""

from __future__ import annotations

import gymnasium as gym

import socialdrive  # noqa: F401  (registers the environment)
from socialdrive.sim.constants import ENV_ID


def make_env(**config):
    return gym.make(ENV_ID, config=config)


def check_kinematics(series, dt: float) -> None:
    """A recorded series (`intent record --series`) against the simulators' update: a vehicle
    moves by v cos(heading) dt per frame, v its speed before the frame, so
    x[t+1] - x[t] = v[t] dt for a vehicle that keeps its lane (the TV here) and lies within
    3 % below it for the AV (cos of its heading during the lane change); y starts on a lane
    centre (4 i, the lanes' width)."""
    import numpy as np

    for case_id, g in series.groupby("case_id"):
        frames = g["frame"].to_numpy()
        assert (np.diff(frames) == 1).all(), f"case {case_id}: frames not consecutive"
        for who in ("ego", "tv"):
            dx = np.diff(g[f"{who}_x"].to_numpy())
            step = g[f"{who}_v"].to_numpy()[:-1] * dt
            if who == "tv":
                np.testing.assert_allclose(dx, step, rtol=1e-6, err_msg=f"case {case_id} tv")
            else:
                assert (dx <= step * (1 + 1e-9)).all() and (dx >= 0.97 * step).all(), \
                    f"case {case_id} ego: dx / (v dt) in {np.min(dx / step)}..{np.max(dx / step)}"
        y0 = g[["ego_y", "tv_y"]].to_numpy()[0]
        np.testing.assert_allclose(y0 - 4.0 * np.round(y0 / 4.0), 0.0, atol=1e-6)
