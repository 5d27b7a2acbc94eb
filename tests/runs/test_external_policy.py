"""Policies written outside the package: a hand-written callable and a Stable-Baselines3 model
trained here, scored by `socialdrive.score` and `socialdrive evaluate --policy`."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import socialdrive
from socialdrive.cli import app
from socialdrive.runs.evaluate import evaluate_policy, summarise
from socialdrive.sim.actions import IDLE, LANE_LEFT
from tests.cli.refusal import refused
from tests.envs import FAST_ENV

MODULE = '''
import numpy as np

def idle(obs):
    return np.full(len(obs), 1)

def left(obs):
    return np.zeros(len(obs), dtype=int)

def broken(obs):
    return np.zeros((len(obs), 3))
'''


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "my_policies.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "my_policies"
    sys.modules.pop("my_policies", None)


def test_a_callable_is_scored_by_score_and_by_the_cli(user_module, tmp_path):
    """IDLE forever never changes lanes (no success); LANE_LEFT at once does. The CLI prints the
    numbers `score` gives (the same evaluation episodes)."""
    idle = socialdrive.score(lambda obs: np.full(len(obs), IDLE), config=FAST_ENV, episodes=20,
                             num_envs=4)
    left = socialdrive.score(lambda obs: np.full(len(obs), LANE_LEFT), config=FAST_ENV,
                             episodes=20, num_envs=4)
    assert idle["episodes"] == left["episodes"] == 20
    assert idle["success_rate"] == 0 and left["success_rate"] > 0
    res = CliRunner().invoke(app, ["evaluate", "--method", "DQN", "--policy",
                                   f"{user_module}:idle", "--episodes", "20", "--num-envs", "4",
                                   "--config", json.dumps(FAST_ENV),
                                   "--out", str(tmp_path / "s.json")])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "s.json").read_text()) == pytest.approx(idle)
    assert "a policy of your own" in res.output


def test_bad_policies_are_refused_by_name(user_module, tmp_path):
    base = ["evaluate", "--method", "DQN", "--episodes", "4", "--num-envs", "2"]
    refused([*base, "--policy", f"{user_module}:nothing"], "no attribute 'nothing'",
            absent="collision_rate=")
    refused([*base, "--policy", "no_such_module_xyz:f"], "cannot import", absent="collision_rate=")
    refused([*base, "--policy", f"{user_module}:broken"], "integer actions",
            absent="collision_rate=")
    (tmp_path / "m.zip").write_bytes(b"not a zip")
    refused([*base, "--policy", str(tmp_path / "m.zip")], "not a Stable-Baselines3 model",
            absent="collision_rate=")


def test_an_sb3_model_zip_is_scored_as_the_projects_sb3_check_scores_it(tmp_path):
    """An SB3 DQN trained here for 600 steps on the batch backend and saved; `evaluate --policy
    model.zip` gives what the project's SB3 check's own adapter (`sb3_check.SB3Policy`) gives on
    the same evaluation episodes."""
    from stable_baselines3 import DQN

    from socialdrive.agents.hyperparams import TABLE_I
    from socialdrive.agents.methods import get_method
    from socialdrive.runs.envs import make_method_env
    from socialdrive.runs.sb3_check import SB3Policy, _make_model
    from socialdrive.runs.sb3_vec_env import SB3VecEnv

    env = SB3VecEnv(make_method_env(get_method("DQN"), 4, "batch", FAST_ENV), seed=5)
    model = _make_model(env, TABLE_I, seed=5)
    model.learn(total_timesteps=600)
    model.save(tmp_path / "model.zip")
    env.close()
    reference = summarise(evaluate_policy(SB3Policy(DQN.load(tmp_path / "model.zip")), "DQN",
                                          12, 3, "batch", FAST_ENV))
    res = CliRunner().invoke(app, ["evaluate", "--method", "DQN", "--policy",
                                   str(tmp_path / "model.zip"), "--episodes", "12",
                                   "--num-envs", "3", "--config", json.dumps(FAST_ENV),
                                   "--out", str(tmp_path / "s.json")])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "s.json").read_text()) == pytest.approx(reference)


def test_voi_plays_a_policy_of_your_own_beside_the_references(user_module):
    """`voi --policy my_policies:idle`: its row on the same episodes; IDLE forever never merges
    (0 % success), and the VOI's lines are those of the run without it."""
    args = ["voi", "--no-planners", "--episodes", "30", "--config", json.dumps(FAST_ENV)]
    res = CliRunner().invoke(app, [*args, "--policy", f"{user_module}:idle"])
    assert res.exit_code == 0, res.output
    row = next(ln for ln in res.output.splitlines() if ln.startswith(f"{user_module}:idle"))
    import re

    collision, success, neither = re.findall(r"(\d+\.\d+) \[", row)[:3]
    assert success == "0.00" and float(collision) + float(neither) == pytest.approx(100.0)
    plain = CliRunner().invoke(app, args)
    voi = lambda out: [ln for ln in out.splitlines() if ln.startswith("voi_success=")]  # noqa: E731
    assert voi(res.output) == voi(plain.output) != []
    refused([*args, "--backend", "highway", "--policy", f"{user_module}:idle"],
            "batch backend only", absent="voi_success=")
