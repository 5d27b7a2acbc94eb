import numpy as np

from socialdrive.agents import TABLE_I, A2CAgent


def test_n_step_returns_cut_at_termination_and_bootstrap_at_truncation():
    a = A2CAgent((2,), 2, TABLE_I.replace(hidden=(8,)))
    g = a.hp.gamma
    rewards = np.array([[1.0], [2.0], [3.0]])
    term = np.array([[False], [True], [False]])
    trunc = np.array([[False], [False], [False]])
    nv = np.array([[10.0], [20.0], [30.0]])
    R = a.returns(rewards, term, trunc, nv)
    assert np.allclose(R[:, 0], [1 + g * 2, 2.0, 3 + g * 30])
    trunc = np.array([[True], [False], [False]])
    term = np.zeros_like(trunc)
    R = a.returns(rewards, term, trunc, nv)
    assert np.isclose(R[0, 0], 1 + g * 10)  # episode ended by time: bootstrap from V(final)
    assert np.isclose(R[1, 0], 2 + g * (3 + g * 30))


def test_update_every_n_steps():
    a = A2CAgent((2,), 2, TABLE_I.replace(hidden=(8,), a2c_n_steps=3))
    for _ in range(7):
        obs = np.zeros((4, 2))
        a.observe(obs, a.explore(obs), np.ones(4), obs, np.zeros(4, bool), np.zeros(4, bool))
    assert a.transitions == 28 and a.updates == 2
