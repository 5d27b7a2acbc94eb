"""`train_group`: the seeds of one (method, settings) group trained in lockstep on one vector env
of S x num_envs envs write, seed by seed, the run folders that training each seed alone
(`train`) writes: the same episodes, the same updates, the same weights."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from socialdrive.agents.methods import get_method, make_agent
from socialdrive.agents.persistence import load_payload
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.train import TrainSettings, train, train_env_seed, train_group
from socialdrive.sim.episode_stats import RecordEpisodes
from tests.envs import FAST_ENV

#: 60 short episodes (most end in a crash within 3 s) on 2 envs: about 350 transitions, past
#: the 200 before learning starts
SMALL = {"episodes": 60, "num_envs": 2, "checkpoint_every": 20, "env_config": FAST_ENV,
         "tensorboard": False}


def _same_run(a: RunFiles, b: RunFiles) -> None:
    drop = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert drop(a.read_episodes()) == drop(b.read_episodes())
    ma, mb = a.read_manifest(), b.read_manifest()
    for key in ("status", "episodes", "transitions", "updates", "settings"):
        assert ma[key] == mb[key], key
    pa, pb = load_payload(a.policy), load_payload(b.policy)
    for name, tensor in pa["policy"]["q"].items():
        assert torch.equal(tensor, pb["policy"]["q"][name]), name


def _reference(s: TrainSettings):
    """One seed trained alone by a loop written here, independently of `train`'s: its own env
    of `num_envs` envs reset with the run's env seed, explore, step, observe; the episodes
    (return, length, crashed, intention) and the Q weights."""
    torch.set_num_threads(1)
    method = get_method(s.method)
    env = RecordEpisodes(make_method_env(method, s.num_envs, s.backend, s.env_config, s.model))
    agent = make_agent(method, env.single_observation_space.shape,
                       int(env.single_action_space.n), s.hp, seed=s.seed)
    obs, _ = env.reset(seed=train_env_seed(s.seed, 0))
    rows = []
    while len(rows) < s.episodes:
        actions = agent.explore(obs)
        nxt, rewards, term, trunc, info = env.step(actions)
        real = np.array(nxt, copy=True)
        for i in np.flatnonzero(term | trunc):
            real[i] = info["final_obs"][i]
        agent.observe(obs, actions, rewards, real, term, trunc)
        for _, o in env.finished:
            if len(rows) < s.episodes:
                rows.append((o.episode_return, o.steps, int(o.crashed), o.tv_intention))
        obs = nxt
    env.close()
    return rows, agent.q.state_dict(), agent.updates


@pytest.mark.parametrize("method", ["DQN", "DQN-YI"])
def test_a_group_writes_what_each_seed_alone_writes(tmp_path, method):
    group = [TrainSettings(method, seed=k, **SMALL) for k in (3, 0, 7)]
    results = train_group(group, tmp_path / "group", progress=False)
    assert [r.status for r in results] == ["trained"] * 3
    for s in group:
        together = RunFiles(tmp_path / "group", method, s.seed)
        rows, weights, updates = _reference(s)
        logged = [(float(r["return"]), int(r["length"]), int(r["crashed"]), r["tv_intention"])
                  for r in together.read_episodes()]
        assert logged == rows
        assert together.read_manifest()["updates"] == updates > 0  # it learned
        policy = load_payload(together.policy)["policy"]["q"]
        for name, tensor in weights.items():
            assert torch.equal(policy[name], tensor), name


def test_a_group_stopped_and_resumed_is_each_seed_stopped_and_resumed(tmp_path):
    """Stopped after 250 transitions a seed (a checkpoint: weights, optimiser, replay, random
    state), resumed: seed by seed what the same stop and resume of the seed alone give; a
    seed finished before is read, not retrained."""
    group = [TrainSettings("DQN", seed=k, **SMALL) for k in (1, 2)]
    train_group(group, tmp_path / "group", progress=False, max_transitions=250)
    for s in group:
        train(s, tmp_path / f"alone{s.seed}", progress=False, max_transitions=250)
        assert RunFiles(tmp_path / "group", "DQN", s.seed).read_manifest()["status"] == "stopped"
    results = train_group(group, tmp_path / "group", resume=True, progress=False)
    assert [r.status for r in results] == ["trained", "trained"]
    for s in group:
        alone = train(s, tmp_path / f"alone{s.seed}", resume=True, progress=False).files
        _same_run(RunFiles(tmp_path / "group", "DQN", s.seed), alone)
    again = train_group(group, tmp_path / "group", resume=True, progress=False)
    assert [r.status for r in again] == ["done before", "done before"]


@pytest.mark.parametrize(("change", "needle"), [
    ({"num_envs": 3}, "differs from seed 0 in num_envs"),
    ({"seed": 0}, "a seed is repeated"),
    ({"method": "Double DQN"}, "differs from seed 0 in method"),
])
def test_a_group_of_other_settings_is_refused(tmp_path, change, needle):
    first = TrainSettings("DQN", seed=0, **SMALL)
    other = dataclasses.replace(TrainSettings("DQN", seed=1, **SMALL), **change)
    with pytest.raises(ValueError, match=needle):
        train_group([first, other], tmp_path, progress=False)


def test_several_seeds_in_one_process_need_the_batch_backend(tmp_path):
    group = [TrainSettings("DQN", seed=k, backend="highway", **SMALL) for k in (0, 1)]
    with pytest.raises(ValueError, match="need the batch backend"):
        train_group(group, tmp_path, progress=False)
