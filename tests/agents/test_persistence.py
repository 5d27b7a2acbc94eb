import numpy as np
import pytest
import torch

from socialdrive.agents import TABLE_I, load_agent, make_agent
from socialdrive.agents.persistence import load_payload

HP = TABLE_I.replace(hidden=(16,), learning_starts=20, buffer_size=200, target_update=7)


def _feed(agent, steps, seed):
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs = rng.random((2, 3))
        agent.observe(obs, agent.explore(obs), rng.random(2), rng.random((2, 3)),
                      rng.random(2) < 0.1, np.zeros(2, bool))


@pytest.mark.parametrize("name", ["DQN", "D3QN", "A2C"])
def test_save_load_gives_the_same_policy(tmp_path, name):
    a = make_agent(name, (3,), 5, HP, seed=1)
    _feed(a, 30, 0)
    a.save(tmp_path / "p.pt")
    b = load_agent(tmp_path / "p.pt")
    x = np.random.default_rng(2).random((50, 3))
    assert type(b) is type(a) and b.flags == a.flags
    assert (a.act(x) == b.act(x)).all()


@pytest.mark.parametrize("name", ["DQN", "Double DQN", "A2C"])
def test_checkpoint_restore_continues_identically(tmp_path, name):
    a = make_agent(name, (3,), 5, HP, seed=1)
    _feed(a, 30, 0)
    a.checkpoint(tmp_path / "c.pt", extra={"episodes": 3})
    b = make_agent(name, (3,), 5, HP, seed=99)
    assert b.restore(load_payload(tmp_path / "c.pt")) == {"episodes": 3}
    _feed(a, 30, 5)
    _feed(b, 30, 5)
    assert a.updates == b.updates and a.transitions == b.transitions
    for p, q in zip(a._policy_state().values(), b._policy_state().values(), strict=True):
        for k in p:
            assert torch.equal(p[k], q[k]), k


def test_missing_corrupt_and_mismatched_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        load_agent(tmp_path / "nope.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="bad.pt"):
        load_agent(bad)
    torch.save({"x": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a socialdrive agent file"):
        load_agent(tmp_path / "other.pt")
    a = make_agent("DQN", (3,), 5, HP)
    a.checkpoint(tmp_path / "c.pt")
    b = make_agent("DQN", (4,), 5, HP)
    with pytest.raises(ValueError, match="obs_shape"):
        b.restore(load_payload(tmp_path / "c.pt"), "c.pt")
