"""One episode recorder for the lane-change envs: per-env return, length and speed, and what happened.

The role of Gymnasium's `RecordEpisodeStatistics` and SB3's `VecMonitor`, over the vector-env API
both backends share (`socialdrive.make_vec`: autoreset SAME_STEP, the last step of an episode under
`final_info`). Every caller counts episodes through it: training (`runs.train`), evaluation
(`runs.evaluate`), the SB3 adapter (`runs.sb3_vec_env`), the scripted-policy runners
(`sim.episodes.run_episode` on one Gymnasium env, `sim.batch.episodes.run_batch_episodes`) and the
labelled interactions of the batch backend.

* `EpisodeRecorder(n)`: the accounting itself. `step(rewards, terminated, truncated, infos)` adds a
  vector step and returns the episodes that ended in it, `(env index, EpisodeOutcome)` in env order.
  An episode's return is the sum of its rewards, its length the number of its steps, its average
  speed the mean of `info["speed"]` over its steps (the ending step's from `final_info`: with
  SAME_STEP autoreset, `infos` already belongs to the next episode there), and `merged_ahead_of_tv`
  whether the TV was behind the AV (`not tv_ahead`) at the step the lane change completed first;
  `lane_change_step` that step (1 = the episode's first step; None without a lane change), which
  takes no part in comparing outcomes.
* `RecordEpisodes(env)`: a vector wrapper holding a recorder; after each `step`, `finished` lists
  the episodes that ended in it.
* `single_env_infos(info, done)`: one Gymnasium env's step as the infos of a 1-env vector step.
* `OUTCOMES`, `outcome_of(crashed, success)`, `outcome_rates(counts, n)`: the one definition of an
  episode's outcome (collision, else success, else neither: exclusive and exhaustive) and of the
  rates with their Wilson 95 % intervals, which training, evaluation, the backends' parity and
  the VOI all summarise with.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from gymnasium.vector import VectorWrapper

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.intervals import wilson

#: the info keys an outcome is made of (besides `speed`), as both backends give them
OUTCOME_KEYS = ("tv_intention", "crashed", "lane_change_completed", "success", "tv_ahead",
                "reached_destination")
STEP_KEYS = (*OUTCOME_KEYS, "speed")
#: an episode's outcome: exclusive and exhaustive (they add up to 100 %)
OUTCOMES = ("collision", "success", "neither")


def outcome_of(crashed: bool, success: bool) -> str:
    """collision if the AV crashed, else success if it completed its lane change, else neither
    (`success` as both backends report it: the lane change completed and no collision)."""
    if crashed:
        return "collision"
    return "success" if success else "neither"


def outcome_rates(counts: Mapping[str, int], n: int) -> dict[str, tuple[float, float, float]]:
    """Each outcome of `OUTCOMES`: (rate, Wilson 95 % low, high) as fractions, from its count
    of n episodes (a rate of nan and the interval (0, 1) when n is 0)."""
    return {k: (counts.get(k, 0) / n if n else float("nan"), *wilson(counts.get(k, 0), n))
            for k in OUTCOMES}


@dataclass(frozen=True)
class EpisodeOutcome:
    """What happened in one episode."""

    seed: int | None
    tv_intention: str
    crashed: bool
    lane_change_completed: bool
    success: bool
    merged_ahead_of_tv: bool  # at the lane change, the TV was behind the AV (the TV yielded)
    tv_ahead_at_end: bool
    reached_destination: bool
    truncated: bool
    steps: int
    episode_return: float
    avg_speed: float
    #: the step at which `lane_change_completed` first became true (1-based), None if never
    lane_change_step: int | None = field(default=None, compare=False)

    @property
    def outcome(self) -> str:
        """collision, success or neither (`outcome_of`)."""
        return outcome_of(self.crashed, self.success)

    def as_dict(self) -> dict:
        return {**asdict(self), "outcome": self.outcome}


class EpisodeRecorder:
    """The running accounting of `num_envs` envs; `step` hands back the episodes that ended."""

    def __init__(self, num_envs: int) -> None:
        check_bounds({"num_envs": num_envs}, {"num_envs": POSITIVE_INTEGER})
        self.num_envs = int(num_envs)
        self.reset()

    def reset(self) -> None:
        """Forget the running episodes (the env was reset)."""
        n = self.num_envs
        self.returns = np.zeros(n)
        self.lengths = np.zeros(n, dtype=np.int64)
        self.speed_sums = np.zeros(n)
        self.lane_changed = np.zeros(n, dtype=bool)
        self.merged_ahead = np.zeros(n, dtype=bool)
        self.lane_change_step = np.zeros(n, dtype=np.int64)  # 0: none yet

    def step(self, rewards: Any, terminated: Any, truncated: Any,
             infos: dict[str, Any]) -> list[tuple[int, EpisodeOutcome]]:
        """Add one vector step; the episodes that ended in it, in env order."""
        terminated = np.asarray(terminated, dtype=bool)
        truncated = np.asarray(truncated, dtype=bool)
        done = terminated | truncated
        final = infos["final_info"] if done.any() else None

        def this_step(key: str, dtype) -> np.ndarray:
            """`infos[key]` of each env's step: the ending envs' from `final_info`."""
            value = np.array(infos[key], dtype=dtype)
            if final is not None:
                value[done] = np.asarray(final[key], dtype=dtype)[done]
            return value

        self.returns += rewards
        self.lengths += 1
        self.speed_sums += this_step("speed", float)
        first = this_step("lane_change_completed", bool) & ~self.lane_changed
        self.merged_ahead |= first & ~this_step("tv_ahead", bool)
        self.lane_changed |= first
        self.lane_change_step[first] = self.lengths[first]
        ended = []
        for i in np.flatnonzero(done):
            ended.append((int(i), EpisodeOutcome(
                seed=None, tv_intention=str(final["tv_intention"][i]),
                crashed=bool(final["crashed"][i]),
                lane_change_completed=bool(final["lane_change_completed"][i]),
                success=bool(final["success"][i]), merged_ahead_of_tv=bool(self.merged_ahead[i]),
                tv_ahead_at_end=bool(final["tv_ahead"][i]),
                reached_destination=bool(final["reached_destination"][i]),
                truncated=bool(truncated[i]), steps=int(self.lengths[i]),
                episode_return=float(self.returns[i]),
                avg_speed=float(self.speed_sums[i] / self.lengths[i]),
                lane_change_step=int(self.lane_change_step[i]) if self.lane_changed[i] else None)))
            self.returns[i], self.lengths[i], self.speed_sums[i] = 0.0, 0, 0.0
            self.lane_change_step[i] = 0
            self.lane_changed[i] = self.merged_ahead[i] = False
        return ended


def single_env_infos(info: dict[str, Any], done: bool) -> dict[str, Any]:
    """One Gymnasium env's step `info` as the infos of a 1-env vector step (SAME_STEP layout:
    the ending step's info under `final_info`)."""
    vec = {key: np.asarray([info[key]]) for key in STEP_KEYS}
    return {**vec, "final_info": vec} if done else vec


class RecordEpisodes(VectorWrapper):
    """A lane-change vector env whose `finished` lists, after each `step`, the episodes that ended
    in it: `(env index, EpisodeOutcome)` in env order (`EpisodeRecorder`)."""

    def __init__(self, env) -> None:
        super().__init__(env)
        self.recorder = EpisodeRecorder(env.num_envs)
        self.finished: list[tuple[int, EpisodeOutcome]] = []

    def reset(self, *, seed=None, options=None):
        out = self.env.reset(seed=seed, options=options)
        self.recorder.reset()
        self.finished = []
        return out

    def step(self, actions):
        obs, rewards, terminated, truncated, infos = self.env.step(actions)
        self.finished = self.recorder.step(rewards, terminated, truncated, infos)
        return obs, rewards, terminated, truncated, infos
