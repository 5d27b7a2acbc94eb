"""Agent.load_policy / check_header: the public side of loading a policy."""

import numpy as np
import pytest

from socialdrive.agents import TABLE_I, make_agent
from socialdrive.agents.persistence import load_payload

HP = TABLE_I.replace(hidden=(16,), learning_starts=20, buffer_size=200)


def test_load_policy_copies_the_policy_and_the_method(tmp_path):
    a = make_agent("DQN-YI", (3,), 5, HP, seed=1)
    a.save(tmp_path / "p.pt")
    b = make_agent("DQN", (3,), 5, HP, seed=7)
    assert b.method == "DQN"
    b.load_policy(load_payload(tmp_path / "p.pt"), "p.pt")
    x = np.random.default_rng(0).random((40, 3))
    assert b.method == "DQN-YI" and (a.act(x) == b.act(x)).all()


def test_a_file_without_method_leaves_none(tmp_path):
    a = make_agent("DQN", (3,), 5, HP)
    data = load_payload(a.save(tmp_path / "p.pt"))
    del data["method"]
    b = make_agent("DQN", (3,), 5, HP)
    b.load_policy(data)
    assert b.method is None


def test_header_and_tensor_mismatches_name_the_file(tmp_path):
    data = load_payload(make_agent("DQN", (3,), 5, HP).save(tmp_path / "p.pt"))
    with pytest.raises(ValueError, match=r"^p\.pt: n_actions=5 does not match this agent's 4"):
        make_agent("DQN", (3,), 4, HP).check_header(data, "p.pt")
    wide = make_agent("DQN", (3,), 5, HP.replace(hidden=(32,)))
    with pytest.raises(ValueError, match=r"^p\.pt: the policy does not fit its header"):
        wide.load_policy(data, "p.pt")
