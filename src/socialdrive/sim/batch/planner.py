"""Look-ahead planners on the batch backend: `planner-blind`, `planner-informed`, `planner-exact`.

At each decision step, for each env not yet changing lanes, the simulator's state is copied into
M scenario copies (`BatchSimulator.copy`: one batched simulator of N * M envs), each copy plays
"merge now (LANE_LEFT), then hold" (`hold_actions`, the gap rules' hold with the post-merge
brake) for `horizon` seconds with the FV and the TVs driven by the simulator's own models, and
the AV merges if no copy's AV collides before the copy's episode ends (its destination or its
duration); otherwise it keeps its lane (`wait_actions`: SLOWER behind a too-close FV or before the lane end,
IDLE otherwise, as the gap rules wait).  Once changing it holds as in the copies, so what it does after the merge is what
every copy assumed.  What the copies know of the hidden values:

* `planner-blind`: every TV's intention, SVO, reaction time and IDM exponent, and the FV's
  exponent, are redrawn in every copy from the scenario's population (`scenario.hidden_draws`,
  the scenario's own draws); when the population has both intentions (`tv_intention` None),
  copy 0 has every TV passing and copy 1 every TV yielding (their other hidden values drawn);
* `planner-informed`: the true intentions, the other hidden values redrawn (the SVO from each
  TV's true class);
* `planner-exact`: the true state (one copy: the simulator is deterministic), perfect foresight,
  an upper bound and never a blind reference.

Batch only: the copies are the batch simulator's arrays (highway-env has no cheap exact copy).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from socialdrive.bounds import check_bounds, integer, number
from socialdrive.sim.actions import LANE_LEFT
from socialdrive.sim.batch.policies import policy_state
from socialdrive.sim.batch.scenario import hidden_draws, uniform_columns
from socialdrive.sim.config import YIELDING
from socialdrive.sim.constants import AV
from socialdrive.sim.policies import hold_actions, wait_actions

PLANNERS = ("planner-blind", "planner-informed", "planner-exact")
#: scenario copies per env and decision (blind, informed), and the look-ahead (s)
COPIES = 16
HORIZON = 6.0
#: envs rolled out at a time (times the copies: the copies' state is a few kB an env)
PLAN_BATCH = 1024


@dataclass(frozen=True)
class PlannerSettings:
    copies: int = COPIES
    horizon: float = HORIZON

    def __post_init__(self) -> None:
        check_bounds({"copies": self.copies, "horizon": self.horizon},
                     {"copies": integer(2, 1024), "horizon": number(0.5, 60)}, what="planner:")


def rollout_collides(sim, rows: np.ndarray, kind: str, settings: PlannerSettings,
                     rng: np.random.Generator) -> np.ndarray:
    """(len(rows),) bool: some copy of env rows[i] collides under "merge now, then hold"
    within the horizon (before the copy's episode ends)."""
    reps = 1 if kind == "planner-exact" else settings.copies
    copies = sim.copy(rows, reps)
    if kind != "planner-exact":
        c, k = sim.config, sim.tv_count
        u = rng.random((copies.n, len(uniform_columns(k))))
        yielding = None
        if kind == "planner-informed":
            yielding = copies.intentions == YIELDING
        elif c["tv_intention"] is None:  # the corner cases: every TV passing, every TV yielding
            names = uniform_columns(k)
            cols = [names.index("intention")] + [names.index(f"intention{j}") for j in range(1, k)]
            yielding = u[:, cols] < c["p_yield"]
            m = np.arange(copies.n) % reps
            yielding[m == 0] = False
            yielding[m == 1] = True
        h = hidden_draws(c, u, yielding)
        copies.set_hidden(h["tv_intention"], h["tv_svo_deg"], h["tv_reaction_time"], h["tv_delta"],
                          h["fv_delta"])
    steps = max(1, int(round(settings.horizon * sim.config["policy_frequency"])))
    collided = np.zeros(copies.n, dtype=bool)
    ended = np.zeros(copies.n, dtype=bool)
    actions = np.full(copies.n, LANE_LEFT, dtype=np.int64)
    for _ in range(steps):
        copies.step(actions)
        collided |= copies.state.crashed[:, AV] & ~ended
        ended |= copies.terminated() | copies.truncated()
        if ended.all():
            break
        actions = hold_actions(policy_state(copies))
    return collided.reshape(rows.size, reps).any(axis=1)


class LookAheadPlanner:
    """A planner policy over the envs of a `BatchVectorEnv`: planner(venv) -> actions (N,).

    `first_episode_only`: an env reset after its first step (SAME_STEP autoreset: its first
    episode has ended) is no longer planned for (it waits): the episode runners of
    `socialdrive voi` count each env's first episode only, so this saves the look-aheads of
    episodes nobody counts and changes no counted number."""

    def __init__(self, kind: str, settings: PlannerSettings | None = None, seed=0,
                 first_episode_only: bool = True) -> None:
        if kind not in PLANNERS:
            raise ValueError(f"unknown planner {kind!r}; allowed: {', '.join(PLANNERS)}")
        self.kind = kind
        self.settings = settings or PlannerSettings()
        self.rng = np.random.default_rng(seed)
        self.first_episode_only = first_episode_only
        self._venv: Any = None
        self._retired: np.ndarray | None = None

    def __call__(self, venv) -> np.ndarray:
        return self.act(venv.sim, venv)

    def act(self, sim, key: Any = None) -> np.ndarray:
        """The actions of the N envs of `sim` (`key`: what identifies the run, for the
        first-episode bookkeeping; a new key starts afresh)."""
        s = policy_state(sim)
        if key is not self._venv or self._retired is None or self._retired.size != sim.n:
            self._venv, self._retired = key, np.zeros(sim.n, dtype=bool)
            first_call = True
        else:
            first_call = False
        if self.first_episode_only and not first_call:
            self._retired |= sim.state.steps == 0
        changing = s.target_lane[:, AV] != s.start_lane
        wait = wait_actions(s)
        actions = np.where(changing, hold_actions(s), wait)
        todo = np.flatnonzero(~changing & ~self._retired)
        for start in range(0, todo.size, PLAN_BATCH):
            rows = todo[start:start + PLAN_BATCH]
            safe = ~rollout_collides(sim, rows, self.kind, self.settings, self.rng)
            actions[rows] = np.where(safe, LANE_LEFT, wait[rows])
        return actions


__all__ = ["COPIES", "HORIZON", "PLANNERS", "LookAheadPlanner", "PlannerSettings",
           "rollout_collides"]
