"""The paper's reward, eq. (20)-(25), term by term, with no hidden normalisation.

    R = r_or * (r_c + r_rl + r_e)          (all weights omega = 1)
    r_c  = -1 on collision, else 0
    r_rl = lanes moved from the AV's starting lane toward the target side / max(lanes - 1, 1)
    r_or = 1.5 on the road, else 0
    r_e  = clip((v_forward - 20) / (30 - 20), 0, 1)
"""

from __future__ import annotations

import numpy as np

V_MIN, V_MAX = 20.0, 30.0
ON_ROAD_REWARD = 1.5


def reward_terms(crashed, lanes_moved, lanes_count: int, on_road, forward_speed) -> dict:
    """Each term of eq. (20) for one step: floats for one env, arrays (N,) for a batch.

    `lanes_moved` counts lanes from the AV's starting lane toward the target side (the TV's side):
    0 in the starting lane, 1 in the adjacent lane, ...; moving away from the target side counts
    negative (it cannot happen from the rightmost lane).
    """
    terms = {
        "r_c": np.where(crashed, -1.0, 0.0),
        "r_rl": np.asarray(lanes_moved) / max(lanes_count - 1, 1),
        "r_or": np.where(on_road, ON_ROAD_REWARD, 0.0),
        "r_e": np.clip((np.asarray(forward_speed) - V_MIN) / (V_MAX - V_MIN), 0.0, 1.0),
    }
    if np.ndim(terms["r_e"]) == 0 and np.ndim(terms["r_c"]) == 0:
        return {k: float(v) for k, v in terms.items()}
    return terms


def total_reward(terms: dict):
    """Eq. (20): R = r_or * (r_c + r_rl + r_e)."""
    return terms["r_or"] * (terms["r_c"] + terms["r_rl"] + terms["r_e"])
