"""examples/dqn_yi.py (the single-file DQN-YI) trains what `train` trains: the same episodes and
the same weights, bit for bit, from the same seed and settings (the torch update)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import torch

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.agents.persistence import load_payload
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.train import TrainSettings, train
from tests.envs import FAST_ENV

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "dqn_yi.py"
# early learning and target copies, so that the updates and the copies are compared too
HP = TABLE_I.replace(learning_starts=40, target_update=50, buffer_size=300)


def _example():
    spec = importlib.util.spec_from_file_location("dqn_yi_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_single_file_example_trains_what_train_trains(tmp_path):
    q, rows = _example().train(seed=5, episodes=30, num_envs=2, config=FAST_ENV, hp=HP,
                               log=lambda *_: None)
    s = TrainSettings("DQN-YI", seed=5, episodes=30, num_envs=2, env_config=FAST_ENV, hp=HP,
                      tensorboard=False, checkpoint_every=1000)
    train(s, tmp_path, progress=False)
    files = RunFiles(tmp_path, "DQN-YI", 0 + 5)
    logged = [{"return": float(r["return"]), "length": int(r["length"]),
               "crashed": int(r["crashed"]), "success": int(r["success"])}
              for r in files.read_episodes()]
    assert logged == [{k: type(logged[0][k])(v) for k, v in r.items()} for r in rows]
    assert int(files.read_episodes()[-1]["env_steps"]) > HP.learning_starts + 50  # updates ran
    want = load_payload(files.policy)["policy"]["q"]
    got = q.state_dict()
    assert want.keys() == got.keys()
    assert all(torch.equal(want[k], got[k]) for k in want)
