import numpy as np
import pytest
import torch

from socialdrive.agents import TABLE_I, DQNAgent, make_agent
from socialdrive.agents.networks import QNetwork

SMALL = TABLE_I.replace(hidden=(32,), buffer_size=500, learning_starts=50, target_update=100)


def test_methods_are_flags_of_one_dqn():
    for name, double, dueling in [("DQN", False, False), ("Double DQN", True, False),
                                  ("Dueling DQN", False, True), ("D3QN", True, True),
                                  ("DQN-YI", False, False)]:
        a = make_agent(name, (4,), 3, SMALL)
        assert type(a) is DQNAgent and (a.double, a.dueling) == (double, dueling)


def test_dueling_head_is_value_plus_centred_advantage():
    net = QNetwork(4, 5, (16,), dueling=True)
    x = torch.randn(7, 4)
    q = net(x)
    v = net.value(net.trunk(x))
    assert torch.allclose(q.mean(dim=1, keepdim=True), v, atol=1e-6)


def _set_linear_q(agent, w_online, w_target):
    """Make both networks ignore the input: Q(s, a) = bias[a] of the last layer."""
    for net, w in ((agent.q, w_online), (agent.q_target, w_target)):
        with torch.no_grad():
            for p in net.parameters():
                p.zero_()
            net.head.bias.copy_(torch.tensor(w))


def test_double_dqn_target_uses_online_argmax_and_target_value():
    plain = DQNAgent((2,), 3, SMALL, double=False)
    double = DQNAgent((2,), 3, SMALL, double=True)
    for a in (plain, double):
        _set_linear_q(a, [0.0, 5.0, 1.0], [3.0, 2.0, 4.0])
    r = torch.tensor([1.0, 1.0])
    nxt = torch.zeros(2, 2)
    term = torch.tensor([0.0, 1.0])
    # plain: max of target = 4; double: target's value of online argmax (1) = 2
    assert torch.allclose(plain.td_target(r, nxt, term), torch.tensor([1 + 0.9 * 4, 1.0]))
    assert torch.allclose(double.td_target(r, nxt, term), torch.tensor([1 + 0.9 * 2, 1.0]))


def test_target_network_is_copied_every_target_update_updates():
    a = DQNAgent((3,), 2, SMALL.replace(target_update=5, learning_starts=0, batch_size=8), seed=0)
    x = np.random.default_rng(0).random((50, 3))
    a.buffer.add(x, np.zeros(50, int), np.ones(50), x, np.zeros(50))

    def same():
        return all(torch.equal(p, q) for p, q in zip(a.q.parameters(), a.q_target.parameters(),
                                                       strict=True))
    for _ in range(4):
        a.update()
    assert not same()
    a.update()
    assert same()


def test_one_update_per_transition_after_warm_up():
    a = DQNAgent((3,), 2, SMALL.replace(learning_starts=40, batch_size=8), seed=0)
    rng = np.random.default_rng(0)
    for _ in range(25):  # 4 envs per step
        obs = rng.random((4, 3))
        a.observe(obs, a.explore(obs), rng.random(4), rng.random((4, 3)), np.zeros(4))
    assert a.transitions == 100 and a.updates == 100 - 40


def _bandit(agent, steps, rng, n=8):
    """Contextual bandit: obs one-hot of the rewarded action among 3; episodes of one step."""
    for _ in range(steps):
        k = rng.integers(0, 3, size=n)
        obs = np.eye(3)[k]
        act = agent.explore(obs)
        agent.observe(obs, act, (act == k).astype(float), obs, np.ones(n), np.zeros(n, bool))
    k = np.arange(3)
    return agent.act(np.eye(3)[k]), k


@pytest.mark.parametrize("name", ["DQN", "D3QN", "A2C"])
def test_agents_learn_a_contextual_bandit(name):
    hp = SMALL.replace(learning_starts=64, a2c_ent_coef=0.0)
    agent = make_agent(name, (3,), 3, hp, seed=3)
    steps = 400 if name == "A2C" else 150  # A2C updates once per 5 steps
    greedy, best = _bandit(agent, steps, np.random.default_rng(1))
    assert (greedy == best).all(), (greedy, best)


def test_untrained_agent_does_not_solve_the_bandit_by_accident():
    # the learning test above could pass vacuously if act() ignored its input
    greedy = [tuple(make_agent("DQN", (3,), 3, SMALL, seed=s).act(np.eye(3))) for s in range(6)]
    assert any(g != (0, 1, 2) for g in greedy)


def test_act_accepts_one_observation_or_a_batch():
    a = make_agent("DQN", (3, 4), 5, SMALL)
    one = a.act(np.zeros((3, 4)))
    assert isinstance(one, int)
    assert a.act(np.zeros((6, 3, 4))).shape == (6,)
    with pytest.raises(ValueError, match="shape"):
        a.act(np.zeros((2, 5)))
