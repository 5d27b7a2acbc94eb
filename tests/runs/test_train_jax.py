"""`train_group` with the JAX update (`TrainSettings.update="jax"`, `agents.jax_group`): the same
algorithm as the torch update to float32 rounding, and a seed's run independent of its
companions, bit for bit."""

from __future__ import annotations

import pytest
import torch

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.agents.persistence import load_payload
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.train import TrainSettings, train_group
from tests.envs import FAST_ENV

#: the JAX tests compile their updates (seconds each) on one worker, beside the Ray tests'
#: worker rather than competing with it (`make test`'s --dist loadgroup)
pytestmark = pytest.mark.xdist_group("jax")

SMALL = {"episodes": 60, "num_envs": 2, "checkpoint_every": 20, "env_config": FAST_ENV,
         "tensorboard": False}


def _episodes(files: RunFiles):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in files.read_episodes()]


def _weights(files: RunFiles):
    return load_payload(files.policy)["policy"]["q"]


@pytest.mark.parametrize("method", ["DQN"])  # D3QN's update: tests/agents/test_batched_update.py
def test_the_jax_update_learns_what_the_torch_update_learns(tmp_path, method):
    """With every action random (epsilon 1: the greedy actions never matter, the generator's
    draws are the same) both updates see the same transitions and batches; after every update of
    the run (about 150, no target copy) the weights agree to float32 rounding."""
    hp = TABLE_I.replace(epsilon=1.0)
    group = {u: [TrainSettings(method, seed=5, hp=hp, update=u, **SMALL)]
             for u in ("torch", "jax")}
    for u, settings in group.items():
        train_group(settings, tmp_path / u, progress=False)
    for k in (5,):
        t, j = RunFiles(tmp_path / "torch", method, k), RunFiles(tmp_path / "jax", method, k)
        assert _episodes(t) == _episodes(j)
        assert t.read_manifest()["updates"] == j.read_manifest()["updates"] > 100
        assert j.read_manifest()["settings"]["update"] == "jax"
        assert "update" not in t.read_manifest()["settings"]  # as run.json files before it
        wt, wj = _weights(t), _weights(j)
        for name in wt:
            scale = float(wt[name].abs().max())
            assert torch.allclose(wt[name], wj[name], rtol=0, atol=1e-4 * scale), name
            assert not torch.equal(wt[name], wj[name]) or name.endswith("bias")  # two updates


def test_a_seed_of_a_jax_group_is_the_same_alone_or_with_companions(tmp_path):
    """Greedy actions and updates of seed 3 (epsilon 0.1: the greedy actions matter) with seed
    0 beside it, or alone: the same episodes and weights, bit for bit."""
    together = [TrainSettings("DQN", seed=k, update="jax", **SMALL) for k in (0, 3)]
    train_group(together, tmp_path / "group", progress=False)
    train_group([together[1]], tmp_path / "alone", progress=False)
    a, b = RunFiles(tmp_path / "group", "DQN", 3), RunFiles(tmp_path / "alone", "DQN", 3)
    assert _episodes(a) == _episodes(b)
    assert a.read_manifest()["updates"] == b.read_manifest()["updates"] > 100
    wa, wb = _weights(a), _weights(b)
    assert all(torch.equal(wa[n], wb[n]) for n in wa)


def test_a_jax_group_stopped_and_resumed_is_each_seed_stopped_and_resumed(tmp_path):
    """Stopped after 250 transitions and resumed (each seed's state written into its torch
    agent's checkpoint and read back): seed 3 with seed 0 beside it as seed 3 alone."""
    pair = [TrainSettings("DQN", seed=k, update="jax", **{**SMALL, "episodes": 45})
            for k in (0, 3)]
    for out, seeds in (("g2", pair), ("a2", pair[1:])):
        train_group(seeds, tmp_path / out, progress=False, max_transitions=250)
        assert RunFiles(tmp_path / out, "DQN", 3).read_manifest()["status"] == "stopped"
        train_group(seeds, tmp_path / out, resume=True, progress=False)
    a, b = RunFiles(tmp_path / "g2", "DQN", 3), RunFiles(tmp_path / "a2", "DQN", 3)
    assert a.read_manifest()["updates"] > 0
    assert _episodes(a) == _episodes(b)
    assert all(torch.equal(x, y) for x, y in zip(_weights(a).values(), _weights(b).values(),
                                                 strict=True))


def test_the_jax_update_is_for_the_dqn_family():
    with pytest.raises(ValueError, match="DQN family"):
        TrainSettings("A2C", update="jax")
    with pytest.raises(ValueError, match="allowed: torch, jax"):
        TrainSettings("DQN", update="tf")


def test_the_cli_trains_a_group(tmp_path):
    import json

    from typer.testing import CliRunner

    from socialdrive.cli import app
    from tests.cli.refusal import refused

    res = CliRunner().invoke(app, ["train", "--method", "DQN", "--seeds", "2,4", "--update", "jax",
                                   "--episodes", "3", "--num-envs", "2", "--config",
                                   json.dumps(FAST_ENV), "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    for k in (2, 4):
        manifest = RunFiles(tmp_path, "DQN", k).read_manifest()
        assert manifest["status"] == "done" and manifest["settings"]["update"] == "jax"
    refused(["train", "--method", "DQN", "--seeds", "1-x", "--out", str(tmp_path / "b")],
            "--seeds '1-x'", absent="wrote")


def test_the_train_commands_default_is_jax_for_the_dqn_family_and_a_resume_keeps_its_own(
        tmp_path):
    """`socialdrive train` without --update: the JAX update for the DQN family (run.json says
    so), torch for A2C; --resume continues a run with the update it started with (a torch run
    from before the default changed is not refused as another experiment)."""
    import json

    from typer.testing import CliRunner

    from socialdrive.cli import app

    def train(method, out, *extra):
        r = CliRunner().invoke(app, ["train", "--method", method, "--episodes", "2",
                                     "--num-envs", "2", "--out", str(out), "--config",
                                     json.dumps(FAST_ENV), *extra])
        assert r.exit_code == 0, r.output
        return RunFiles(out, method, 0).read_manifest()

    assert train("DQN", tmp_path / "a")["settings"]["update"] == "jax"
    assert "update" not in train("A2C", tmp_path / "b")["settings"]  # torch
    torch_run = train("DQN", tmp_path / "c", "--update", "torch")
    assert "update" not in torch_run["settings"]
    again = train("DQN", tmp_path / "c", "--resume", "--episodes", "4")
    assert "update" not in again["settings"] and again["episodes"] == 4
