import pytest
import torch

from socialdrive.agents import TABLE_I, load_agent, make_agent
from socialdrive.agents.methods import check_policy_method

HP = TABLE_I.replace(hidden=(8,), learning_starts=5, buffer_size=50, batch_size=4)


@pytest.mark.parametrize("saved,asked,needle", [
    ("DQN", "A2C", "a policy of DQN, not of --method A2C; pass --method 'DQN'"),
    ("A2C", "DQN", "a policy of A2C, not of --method DQN"),
    ("D3QN", "Dueling DQN", "a policy of D3QN"),
    ("DQN", "DQN-YI", "a policy of DQN, not of --method DQN-YI"),
])
def test_a_policy_of_another_method_is_refused_naming_the_file(tmp_path, saved, asked, needle):
    path = tmp_path / "policy.pt"
    make_agent(saved, (3,), 5, HP).save(path)
    with pytest.raises(ValueError, match="policy.pt") as err:
        check_policy_method(load_agent(path), asked, path)
    assert needle in str(err.value)
    check_policy_method(load_agent(path), saved, path)  # its own method is fine


def test_a_file_without_the_method_is_checked_by_algorithm_flags_and_observation(tmp_path):
    """Policy files written before the method was recorded (the committed results)."""
    path = tmp_path / "old.pt"
    make_agent("Double DQN", (3,), 5, HP).save(path)
    data = torch.load(path, weights_only=True)
    del data["method"]
    torch.save(data, path)
    agent = load_agent(path)
    assert agent.method is None
    check_policy_method(agent, "Double DQN", path, obs_shape=(3,))
    with pytest.raises(ValueError, match="fits --method Double DQN"):
        check_policy_method(agent, "DQN", path)
    with pytest.raises(ValueError, match=r"a dqn \(double\) policy, but --method A2C is a2c"):
        check_policy_method(agent, "A2C", path)
    with pytest.raises(ValueError, match=r"shape \(3,\).*gives \(4,\)"):
        check_policy_method(agent, "Double DQN", path, obs_shape=(4,))
