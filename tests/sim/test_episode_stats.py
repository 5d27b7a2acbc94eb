"""The episode recorder against hand-worked episodes of a tiny fake vector env, and against a
plain per-env reference loop on both real backends."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.vector import VectorEnv

import socialdrive
from socialdrive.sim.episode_stats import (
    EpisodeOutcome,
    EpisodeRecorder,
    RecordEpisodes,
    single_env_infos,
)

# an env step of a fake episode: reward, speed, lane_change_completed, tv_ahead
# an episode: its steps, how it ends ("term" / "trunc"), and its final flags
EPISODES = {
    0: [  # ends at step 3 together with env 1, then an episode of one step
        {"steps": [(1.0, 10.0, False, True), (2.0, 20.0, True, False), (4.0, 30.0, True, True)],
         "end": "term", "crashed": True, "success": False, "reached": False, "tv": "yielding"},
        {"steps": [(0.5, 7.0, False, True)],
         "end": "trunc", "crashed": False, "success": False, "reached": False, "tv": "passing"},
        {"steps": [(0.0, 1.0, False, False)] * 9, "end": "trunc", "crashed": False,
         "success": False, "reached": False, "tv": "passing"},
    ],
    1: [  # lane change completed at the ending step itself, TV ahead there
        {"steps": [(10.0, 1.0, False, False), (20.0, 2.0, False, False), (40.0, 3.0, True, True)],
         "end": "trunc", "crashed": False, "success": True, "reached": True, "tv": "passing"},
        {"steps": [(-1.0, 5.0, True, False), (-2.0, 6.0, True, True)],
         "end": "term", "crashed": False, "success": True, "reached": True, "tv": "yielding"},
        {"steps": [(0.0, 1.0, False, False)] * 9, "end": "trunc", "crashed": False,
         "success": False, "reached": False, "tv": "passing"},
    ],
    2: [  # the very first step of the vector env ends an episode
        {"steps": [(3.0, 12.0, True, False)],
         "end": "term", "crashed": True, "success": False, "reached": False, "tv": "passing"},
        {"steps": [(0.25, 8.0, False, False)] * 4,
         "end": "term", "crashed": False, "success": False, "reached": True, "tv": "yielding"},
        {"steps": [(0.0, 1.0, False, False)] * 9, "end": "trunc", "crashed": False,
         "success": False, "reached": False, "tv": "passing"},
    ],
}

# what the recorder must hand back, worked out by hand: (vector step, env, outcome)
EXPECTED = [
    (1, 2, dict(tv_intention="passing", crashed=True, lane_change_completed=True, success=False,
                merged_ahead_of_tv=True, tv_ahead_at_end=False, reached_destination=False,
                truncated=False, steps=1, episode_return=3.0, avg_speed=12.0)),
    (3, 0, dict(tv_intention="yielding", crashed=True, lane_change_completed=True, success=False,
                merged_ahead_of_tv=True, tv_ahead_at_end=True, reached_destination=False,
                truncated=False, steps=3, episode_return=7.0, avg_speed=20.0)),
    (3, 1, dict(tv_intention="passing", crashed=False, lane_change_completed=True, success=True,
                merged_ahead_of_tv=False, tv_ahead_at_end=True, reached_destination=True,
                truncated=True, steps=3, episode_return=70.0, avg_speed=2.0)),
    (4, 0, dict(tv_intention="passing", crashed=False, lane_change_completed=False, success=False,
                merged_ahead_of_tv=False, tv_ahead_at_end=True, reached_destination=False,
                truncated=True, steps=1, episode_return=0.5, avg_speed=7.0)),
    (5, 1, dict(tv_intention="yielding", crashed=False, lane_change_completed=True, success=True,
                merged_ahead_of_tv=True, tv_ahead_at_end=True, reached_destination=True,
                truncated=False, steps=2, episode_return=-3.0, avg_speed=5.5)),
    (5, 2, dict(tv_intention="yielding", crashed=False, lane_change_completed=False, success=False,
                merged_ahead_of_tv=False, tv_ahead_at_end=False, reached_destination=True,
                truncated=False, steps=4, episode_return=1.0, avg_speed=8.0)),
]

# what a reset info says (SAME_STEP: the returned info of an ending env is the next episode's
# first one): values no episode has, so that reading it instead of final_info shows
RESET_INFO = {"speed": 1000.0, "lane_change_completed": True, "tv_ahead": True,
              "crashed": True, "success": True, "reached_destination": True,
              "tv_intention": "reset"}


class FakeVecEnv(VectorEnv):
    """Plays the scripted `EPISODES` with SAME_STEP autoreset, infos as `make_vec` gives them."""

    def __init__(self) -> None:
        self.num_envs = len(EPISODES)
        self.single_observation_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.single_action_space = spaces.Discrete(5)
        self.observation_space = spaces.Box(-1.0, 1.0, (self.num_envs, 1), np.float32)
        self.action_space = spaces.MultiDiscrete([5] * self.num_envs)
        self.reset()

    def reset(self, *, seed=None, options=None):
        self.episode = [0] * self.num_envs
        self.t = [0] * self.num_envs
        return np.zeros((self.num_envs, 1), np.float32), self._infos([RESET_INFO] * self.num_envs)

    def _infos(self, per_env: list[dict]) -> dict:
        out = {}
        for key in RESET_INFO:
            dtype = object if key == "tv_intention" else type(RESET_INFO[key])
            out[key] = np.array([d[key] for d in per_env], dtype=dtype)
            out[f"_{key}"] = np.ones(self.num_envs, dtype=bool)
        return out

    def step(self, actions):
        n = self.num_envs
        rewards, term, trunc = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)
        step_info, now = [], []
        for i in range(n):
            ep = EPISODES[i][self.episode[i]]
            reward, speed, lcc, tv_ahead = ep["steps"][self.t[i]]
            self.t[i] += 1
            last = self.t[i] == len(ep["steps"])
            rewards[i] = reward
            term[i], trunc[i] = last and ep["end"] == "term", last and ep["end"] == "trunc"
            info = {"speed": speed, "lane_change_completed": lcc, "tv_ahead": tv_ahead,
                    "crashed": last and ep["crashed"], "success": last and ep["success"],
                    "reached_destination": last and ep["reached"], "tv_intention": ep["tv"]}
            step_info.append(info)
            if last:
                self.episode[i] += 1
                self.t[i] = 0
            now.append(RESET_INFO if last else info)
        done = term | trunc
        infos = self._infos(now)
        if done.any():
            final = self._infos([step_info[i] if done[i] else RESET_INFO for i in range(n)])
            infos.update(final_info=final, _final_info=done.copy(),
                         final_obs=np.zeros(n, dtype=object), _final_obs=done.copy())
        return np.zeros((n, 1), np.float32), rewards, term, trunc, infos


def _play(steps: int) -> list[tuple[int, int, EpisodeOutcome]]:
    env = RecordEpisodes(FakeVecEnv())
    env.reset()
    got = []
    for t in range(1, steps + 1):
        env.step(np.ones(env.num_envs, dtype=np.int64))
        got += [(t, i, o) for i, o in env.finished]
    return got


def test_recorder_gives_the_hand_worked_episodes():
    got = _play(6)
    assert [(t, i) for t, i, _ in got] == [(t, i) for t, i, _ in EXPECTED]
    for (_, _, o), (_, _, want) in zip(got, EXPECTED, strict=True):
        assert o == EpisodeOutcome(seed=None, **want)


def test_finished_lists_only_the_last_step_and_reset_forgets_running_episodes():
    env = RecordEpisodes(FakeVecEnv())
    env.reset()
    env.step(np.ones(3, dtype=np.int64))
    assert [i for i, _ in env.finished] == [2]
    env.step(np.ones(3, dtype=np.int64))
    assert env.finished == []
    env.reset()  # the fake env starts its scripts again; the recorder forgets steps 1-2
    for _ in range(3):
        env.step(np.ones(3, dtype=np.int64))
    assert [(i, o.steps, o.episode_return) for i, o in env.finished] == [(0, 3, 7.0), (1, 3, 70.0)]


def test_single_env_infos_and_recorder_of_one_env():
    rec = EpisodeRecorder(1)
    infos = [{"speed": 4.0, "lane_change_completed": False, "tv_ahead": True, "crashed": False,
              "success": False, "reached_destination": False, "tv_intention": "passing"},
             {"speed": 8.0, "lane_change_completed": True, "tv_ahead": False, "crashed": False,
              "success": True, "reached_destination": True, "tv_intention": "passing"}]
    assert rec.step([1.5], [False], [False], single_env_infos(infos[0], False)) == []
    [(i, o)] = rec.step([2.0], [False], [True], single_env_infos(infos[1], True))
    assert i == 0
    assert o == EpisodeOutcome(seed=None, tv_intention="passing", crashed=False,
                               lane_change_completed=True, success=True, merged_ahead_of_tv=True,
                               tv_ahead_at_end=False, reached_destination=True, truncated=True,
                               steps=2, episode_return=3.5, avg_speed=6.0)


def test_recorder_refuses_a_bad_num_envs():
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="num_envs"):
            EpisodeRecorder(bad)


def _reference(log: list, n: int) -> list[tuple[int, int, dict]]:
    """Each env's episodes by a plain loop over the logged vector steps, one env at a time."""
    out = []
    for i in range(n):
        ret, steps, speeds, merged, changed = 0.0, 0, [], False, False
        for t, (rewards, term, trunc, infos) in enumerate(log):
            done = bool(term[i] or trunc[i])
            src = infos["final_info"] if done else infos
            info = {k: src[k][i] for k in ("speed", "lane_change_completed", "tv_ahead",
                                           "crashed", "success", "tv_intention")}
            ret += float(rewards[i])
            steps += 1
            speeds.append(float(info["speed"]))
            if info["lane_change_completed"] and not changed:
                merged, changed = not info["tv_ahead"], True
            if done:
                out.append((t, i, {"steps": steps, "episode_return": ret,
                                   "avg_speed": sum(speeds) / steps, "merged_ahead_of_tv": merged,
                                   "crashed": bool(info["crashed"]),
                                   "success": bool(info["success"]),
                                   "tv_intention": str(info["tv_intention"]),
                                   "truncated": bool(trunc[i])}))
                ret, steps, speeds, merged, changed = 0.0, 0, [], False, False
    return sorted(out)


@pytest.mark.parametrize("backend,steps", [("batch", 400), ("highway", 60)])
def test_recorder_equals_a_plain_loop_on_both_backends(backend, steps):
    env = RecordEpisodes(socialdrive.make_vec(3, backend=backend, seed=5))
    env.reset()
    rng = np.random.default_rng(0)
    log, got = [], []
    for t in range(steps):
        _, rewards, term, trunc, infos = env.step(rng.integers(5, size=3))
        log.append((rewards.copy(), term.copy(), trunc.copy(), infos))
        got += [(t, i, o) for i, o in env.finished]
    env.close()
    want = _reference(log, 3)
    assert len(want) >= 3
    assert [(t, i) for t, i, _ in got] == [(t, i) for t, i, _ in sorted(want)]
    for (_, _, o), (_, _, w) in zip(got, want, strict=True):
        assert {key: getattr(o, key) for key in w} == w  # exactly: the same sums in the same order


def test_lane_change_step_is_the_first_step_with_the_lane_change_completed():
    """Hand-worked from `EPISODES`: env 0's first episode completes it at its step 2, env 1's
    first at its ending step 3 and its second at its step 1; episodes without one give None."""
    assert [o.lane_change_step for _, _, o in _play(6)] == [1, 2, 3, None, 1, None]
