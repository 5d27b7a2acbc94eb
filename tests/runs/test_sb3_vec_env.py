import numpy as np

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.agents.methods import get_method
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.job import EvalSettings
from socialdrive.runs.sb3_check import sb3_job
from socialdrive.runs.sb3_vec_env import SB3VecEnv
from tests.envs import FAST_ENV


def _env(n=3):
    return SB3VecEnv(make_method_env(get_method("DQN"), n, "batch", FAST_ENV), seed=5)


def test_sb3_conventions_for_done_steps():
    env = _env()
    obs = env.reset()
    assert obs.shape == (3, 12) and obs.dtype == np.float32
    rng = np.random.default_rng(0)
    total = np.zeros(3)
    finished, done_seen = [], 0
    for _ in range(60):
        env.step_async(rng.integers(0, 5, 3))
        obs, rewards, dones, infos = env.step_wait()
        total += rewards
        for i in np.flatnonzero(dones):
            done_seen += 1
            info = infos[i]
            assert info["terminal_observation"].shape == (12,)
            assert not np.array_equal(info["terminal_observation"], obs[i])  # next episode's
            assert isinstance(info["TimeLimit.truncated"], bool)
            finished.append(total[i])
            assert np.isclose(info["episode"]["r"], total[i], atol=1e-4)
            total[i] = 0.0
        for i in np.flatnonzero(~dones):
            assert "terminal_observation" not in infos[i]
    assert done_seen > 3
    assert np.allclose(env.returns, finished, atol=1e-4)
    env.close()


def test_the_same_reset_seed_gives_the_same_first_observation():
    assert np.array_equal(_env().reset(), _env().reset())


def test_sb3_job_trains_on_n_envs_and_evaluates(tmp_path):
    hp = TABLE_I.replace(learning_starts=10, batch_size=8)
    ev = EvalSettings(episodes=6, num_envs=3, env_config=FAST_ENV)
    r = sb3_job(str(tmp_path), 0, 8, ev, hp, FAST_ENV, num_envs=4)
    import json
    run = json.loads((tmp_path / "sb3-dqn" / "seed0" / "run.json").read_text())
    assert run["num_envs"] == 4 and run["episodes"] >= 8 and len(run["returns"]) == run["episodes"]
    s = r["eval"]["summary"]
    assert abs(s["collision_rate"] + s["success_rate"] + s["neither_rate"] - 1) < 1e-9
