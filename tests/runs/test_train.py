import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from socialdrive.agents.persistence import load_payload
from socialdrive.runs import train as train_module
from socialdrive.runs.folder import EPISODE_FIELDS, RunFiles
from socialdrive.runs.train import TrainSettings, train
from tests.envs import FAST_ENV

TINY = {"episodes": 6, "checkpoint_every": 2, "env_config": FAST_ENV, "tensorboard": False}


def test_a_run_writes_its_files(tmp_path):
    files = train(TrainSettings("DQN", seed=1, num_envs=2, **TINY), tmp_path,
                  progress=False).files
    rows = files.read_episodes()
    assert len(rows) == 6 and list(rows[0]) == list(EPISODE_FIELDS)
    assert [int(r["episode"]) for r in rows] == list(range(6))
    assert files.policy.is_file() and files.checkpoint.is_file()
    m = files.read_manifest()
    assert m["status"] == "done" and m["episodes"] == 6 and m["settings"]["seed"] == 1
    assert m["transitions"] >= sum(int(r["length"]) for r in rows)


def test_an_existing_run_needs_resume_and_the_same_settings(tmp_path):
    s = TrainSettings("DQN", **TINY)
    train(s, tmp_path, progress=False)
    with pytest.raises(ValueError, match="--resume"):
        train(s, tmp_path, progress=False)
    again = train(s, tmp_path, resume=True, progress=False)  # done: nothing to do
    assert again.status == "done before"
    assert len(again.files.read_episodes()) == 6
    with pytest.raises(ValueError, match="num_envs"):
        train(TrainSettings("DQN", num_envs=3, **TINY), tmp_path, resume=True, progress=False)


def test_a_resumed_run_extends_to_more_episodes(tmp_path):
    train(TrainSettings("A2C", **TINY), tmp_path, progress=False)
    result = train(TrainSettings("A2C", **{**TINY, "episodes": 9}), tmp_path, resume=True,
                   progress=False)
    assert result.status == "trained" and result.timing["transitions"] > 0
    assert len(result.files.read_episodes()) == 9


@pytest.mark.parametrize("bad", [{"method": "DQN-XL"}, {"seed": -1}, {"episodes": 0},
                                 {"num_envs": 0}, {"backend": "carla"}])
def test_bad_settings_are_refused(tmp_path, bad):
    with pytest.raises(ValueError):
        train(TrainSettings(**{"method": "DQN", **TINY, **bad}), tmp_path, progress=False)


def test_sigkill_loses_at_most_one_checkpoint_interval(tmp_path, monkeypatch):
    """Kill a training process with SIGKILL after a checkpoint; --resume finishes the run."""
    out = tmp_path / "runs"
    # long enough that the kill always lands before the end, even on an idle machine: the first
    # checkpoint with updates (learning starts after 200 transitions) is at about episode 36 of
    # FAST_ENV, and the kill follows within a poll (0.05 s, a few episodes); 400 cost 12 s more
    n = 100
    cmd = [sys.executable, "-m", "socialdrive.cli", "train", "--method", "DQN", "--episodes",
           str(n), "--checkpoint-every", "4", "--out", str(out), "--config", json.dumps(FAST_ENV),
           "--update", "torch"]  # as the resume below
    files = RunFiles(out, "DQN", 0)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            # a checkpoint after the first gradient updates (so that the optimiser has state)
            ckpt = load_payload(files.checkpoint) if files.checkpoint.exists() else None
            if ckpt and ckpt["extra"].get("episodes", 0) >= 8 and ckpt["counters"]["updates"]:
                break
            time.sleep(0.05)
        else:
            pytest.fail("no checkpoint within 120 s")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    saved = load_payload(files.checkpoint)["extra"]["episodes"]
    assert 8 <= saved < n  # several episodes may end at the step that crosses 8
    before = files.read_episodes()
    # the log is written just before its checkpoint: a kill between the two leaves the log at
    # most one interval (4 episodes, + up to 7 more ending on the same step of 8 envs) ahead;
    # the resume keeps exactly the checkpoint's episodes of it
    assert saved <= len(before) <= saved + 4 + 7
    assert files.read_manifest()["status"] == "running"
    ckpt = load_payload(files.checkpoint)
    agent = _restored_agent(out, n, monkeypatch)
    _assert_agent_is_the_checkpoints(agent, ckpt)
    done = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = files.read_episodes()
    assert len(after) == n and after[:saved] == before[:saved]
    assert files.read_manifest()["status"] == "done"
    # the counters continue from the checkpoint's: episode numbers, env steps, updates
    assert [int(r["episode"]) for r in after] == list(range(n))
    assert int(after[saved]["env_steps"]) > ckpt["counters"]["transitions"]
    final = files.read_manifest()
    assert final["transitions"] > ckpt["counters"]["transitions"]
    assert final["updates"] > ckpt["counters"]["updates"]


def _restored_agent(out, n, monkeypatch):
    """The agent of a `--resume` as it stands when training restarts (before its first step):
    the settings of the CLI command above, stopped at once (`max_transitions=0`)."""
    captured = []
    real = train_module.make_agent

    def spy(*args, **kwargs):
        captured.append(real(*args, **kwargs))
        return captured[-1]

    monkeypatch.setattr(train_module, "make_agent", spy)
    s = TrainSettings("DQN", episodes=n, num_envs=8, checkpoint_every=4, env_config=FAST_ENV)
    train(s, out, resume=True, progress=False, max_transitions=0)
    monkeypatch.undo()
    assert len(captured) == 1
    return captured[0]


def _assert_agent_is_the_checkpoints(agent, ckpt):
    """Weights, optimiser, replay memory, counters and random state equal the checkpoint file's
    (read with torch.load, not through the agent): a resume with fresh networks, optimiser or
    memory fails here even when the episode log looks right."""
    for name, net in (("q", agent.q), ("q_target", agent.q_target)):
        saved = ckpt["policy"]["q"] if name == "q" else ckpt["training"]["q_target"]
        mine = net.state_dict()
        assert mine.keys() == saved.keys()
        assert all(torch.equal(mine[k], saved[k]) for k in saved), name
    opt, saved_opt = agent.optimizer.state_dict(), ckpt["training"]["optimizer"]
    assert opt["state"].keys() == saved_opt["state"].keys() and opt["state"]  # Adam has moments
    for i, st in saved_opt["state"].items():
        for k, v in st.items():
            assert torch.equal(torch.as_tensor(opt["state"][i][k]), torch.as_tensor(v)), (i, k)
    buf, saved_buf = agent.buffer, ckpt["training"]["buffer"]
    assert (buf.pos, buf.size) == (saved_buf["pos"], saved_buf["size"]) and buf.size > 0
    for k in ("obs", "next_obs", "actions", "rewards", "terminated"):
        assert np.array_equal(getattr(buf, k), saved_buf[k].numpy()), k
    assert agent.transitions == ckpt["counters"]["transitions"] > 0
    assert agent.updates == ckpt["counters"]["updates"] > 0
    # epsilon schedule: uniform exploration only before learning_starts transitions
    assert agent.exploring_uniformly == (ckpt["counters"]["transitions"] < agent.hp.learning_starts)
    assert agent.rng.bit_generator.state == ckpt["rng"]
    assert torch.equal(torch.get_rng_state(), ckpt["torch_rng"])
