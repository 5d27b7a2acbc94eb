import numpy as np
from gymnasium.utils.env_checker import check_env

from socialdrive.sim.batch.single_env import BatchSingleEnv
from socialdrive.sim.batch.vector_env import BatchVectorEnv


def test_passes_gymnasium_check_env():
    check_env(BatchSingleEnv(), skip_render_check=True)


def test_episodes_are_the_vector_envs_with_the_reset_held_back():
    single, vec = BatchSingleEnv(), BatchVectorEnv(1)
    obs, info = single.reset(seed=3)
    vobs, vinfo = vec.reset(seed=3)
    assert np.array_equal(obs, vobs[0]) and info["tv_intention"] == vinfo["tv_intention"][0]
    rng = np.random.default_rng(0)
    for _ in range(3):  # three episodes in a row
        done = False
        while not done:
            a = int(rng.integers(0, 5))
            obs, r, term, trunc, info = single.step(a)
            vobs, vr, vterm, vtrunc, vinfo = vec.step(np.array([a]))
            done = term or trunc
            assert (term, trunc, r) == (bool(vterm[0]), bool(vtrunc[0]), float(vr[0]))
            want = vinfo["final_obs"][0] if done else vobs[0]
            assert np.array_equal(obs, want)
            assert info["crashed"] == (vinfo["final_info"] if done else vinfo)["crashed"][0]
        obs, info = single.reset()
        assert np.array_equal(obs, vobs[0])  # the episode the vector env had started
