"""`make_vec`: N lane-change envs behind Gymnasium's VectorEnv API, on either backend.

* ``backend="batch"``: `socialdrive.sim.batch.vector_env.BatchVectorEnv` (numpy, fast).
* ``backend="highway"``: `socialdrive.sim.highway.vector_env.HighwayVectorEnv`, a `SyncVectorEnv` of
  `LaneChangeEnv` (the reference).

Both autoreset in SAME_STEP mode, give the same info keys and dtypes (`info["action"]` is -1 after a
reset on both; `info["interaction"]` holds `interaction_state()` of the step, and of the
last step under `final_info`), and offer `interaction_state()`: float64 arrays (num_envs,) named av_x_prev, av_x,
tv_x_prev, tv_x, av_v, tv_v, av_a, tv_a (the x of the last two simulation frames, 0.1 s apart,
and the current speed and acceleration, as `LaneChangeEnv.frame_log()` records them); with a
stream (`tv_count` k > 1) the tv_* ones are (num_envs, k), TV j in column j; then RES's online
inputs tv_has_leader, tv_leader_gap, tv_leader_v, tv_v0 (`constants.RES_STATE_KEYS`), shaped like
the other tv_* ones; then the belief filter's av_y, av_vy, av_lane, tv_lane, av_has_leader,
av_leader_gap, av_leader_v (`constants.BELIEF_STATE_KEYS`, `socialdrive.sim.belief`). Both offer
`tv_count`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds

BACKENDS = ("batch", "highway")


def make_vec(num_envs: int, backend: str = "batch", config: Mapping[str, Any] | None = None,
             seed: int | None = None, render_mode: str | None = None) -> gym.vector.VectorEnv:
    """`num_envs` lane-change envs on `backend`; `seed` seeds the first reset (env i: seed + i,
    each env then draws its episodes from its own stream, on both backends). `render_mode`:
    highway only (the batch backend does not render)."""
    check_bounds({"num_envs": num_envs}, {"num_envs": POSITIVE_INTEGER})
    if backend == "batch":
        from socialdrive.sim.batch.vector_env import BatchVectorEnv

        if render_mode is not None:
            raise ValueError("the batch backend does not render: use backend='highway'")
        return BatchVectorEnv(int(num_envs), config, seed=seed)
    if backend == "highway":
        from socialdrive.sim.highway.vector_env import HighwayVectorEnv

        return HighwayVectorEnv(int(num_envs), config, seed=seed, render_mode=render_mode)
    raise ValueError(f"unknown backend {backend!r}; allowed: {list(BACKENDS)}")
