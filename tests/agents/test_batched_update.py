"""The JAX update over S seeds (`socialdrive.agents.batched`) against `DQNAgent.update`, and a
seed's result against its companions (docs/agents.md, "The batched update")."""

from socialdrive.agents import batched as B  # isort: skip  (first: it sets XLA's flags)

import jax
import numpy as np
import pytest
import torch

from socialdrive.agents import TABLE_I, DQNAgent

#: the JAX tests compile their updates (seconds each) on one worker, beside the Ray tests'
#: worker rather than competing with it (`make test`'s --dist loadgroup)
pytestmark = pytest.mark.xdist_group("jax")

OBS_DIM, N_ACTIONS = 12, 5  # Table I's network: 12-256-256-5


def filled(seed: int, hp=TABLE_I, double=False, dueling=False) -> DQNAgent:
    """An agent whose replay memory is full of seeded random transitions."""
    a = DQNAgent((OBS_DIM,), N_ACTIONS, hp, seed=seed, double=double, dueling=dueling)
    rng = np.random.default_rng([seed, 7])
    n = hp.buffer_size
    a.buffer.add(rng.normal(size=(n, OBS_DIM)), rng.integers(0, N_ACTIONS, n),
                 rng.normal(size=n), rng.normal(size=(n, OBS_DIM)), rng.random(n) < 0.05)
    return a


def feed(agent: DQNAgent, idx: np.ndarray) -> None:
    """The agent's next `update` samples the transitions at `idx` (instead of drawing)."""
    buf = agent.buffer

    def sample(batch_size, rng):
        assert batch_size == len(idx)
        return tuple(torch.from_numpy(getattr(buf, n)[idx])
                     for n in ("obs", "actions", "rewards", "next_obs", "terminated"))
    buf.sample = sample


def host(tree, s=0):
    return jax.tree_util.tree_map(lambda x: np.asarray(x)[s], tree)


def assert_close_to_torch(params: dict, net: torch.nn.Module, what: str) -> None:
    """Every parameter within 1e-5 relative, or 1e-5 of the network's largest |parameter|
    (an element near zero has no relative precision to speak of)."""
    ref = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    assert params.keys() == ref.keys()
    scale = max(float(np.abs(v).max()) for v in ref.values())
    for k, v in ref.items():
        np.testing.assert_allclose(params[k], v, rtol=1e-5, atol=1e-5 * scale,
                                   err_msg=f"{what}: {k}")


CASES = {  # name: (double, dueling, loss, max_grad_norm); every case copies the target every 7
    # (each case compiles its own update: the three cover plain, Double, dueling, both losses,
    # a clip that bites and one that does not; the suite's budget keeps it to three)
    "dqn-clipped": (False, False, "mse", 0.05),
    "double": (True, False, "mse", 10.0),
    "d3qn-huber-clipped": (True, True, "huber", 0.05),
}


@pytest.mark.parametrize("case", CASES)
def test_batched_update_equals_the_torch_update_for_50_updates(case):
    double, dueling, loss, max_norm = CASES[case]
    hp = TABLE_I.replace(target_update=7, max_grad_norm=max_norm, loss=loss)
    agent = filled(3, hp, double, dueling)
    state, cfg = B.state_from_agents([agent]), B.config_of(agent)
    assert (cfg.double, cfg.dueling, cfg.loss, cfg.max_grad_norm) == (double, dueling, loss,
                                                                      max_norm)
    rng = np.random.default_rng(11)
    for k in range(1, 51):
        idx = B.sample_indices(rng, len(agent.buffer), hp.batch_size)
        batch = B.gather([agent.buffer], [idx])
        if k == 1:  # the clip bites where it should (and not where it should not)
            one = host(state)
            grads = jax.grad(B.td_loss)(one.params, one.target, host(batch), cfg)
            norm = float(B.clip_grads(grads, max_norm)[1])
            assert (norm > max_norm) == (max_norm < 1), norm
        feed(agent, idx)
        torch_loss = agent.update()
        state, losses = B.update(state, batch, cfg)
        assert float(losses[0]) == pytest.approx(torch_loss, rel=1e-5), f"update {k}"
        assert_close_to_torch(host(state.params), agent.q, f"update {k}")
        if k % 7 == 0:  # the target copy, on both sides
            assert_close_to_torch(host(state.target), agent.q_target, f"target after {k}")
            assert all(np.array_equal(host(state.target)[n], host(state.params)[n])
                       for n in state.params)
    assert int(state.updates[0]) == agent.updates == 50
    assert float(state.step[0]) == 50.0
    assert_close_to_torch(host(state.target), agent.q_target, "target after 50")


def test_state_round_trip_through_torch_agents_continues_the_same_run():
    """JAX updates, then the state written into the torch agent (q, q_target, Adam's state,
    updates), then torch's own updates: the same as JAX going on (checkpoints keep the torch
    layout)."""
    hp = TABLE_I.replace(target_update=5, max_grad_norm=0.5)
    agent, twin = filled(0, hp, dueling=True), filled(0, hp, dueling=True)
    cfg = B.config_of(agent)
    state = B.state_from_agents([agent])
    rng = np.random.default_rng(5)
    batches = [B.sample_indices(rng, len(agent.buffer), hp.batch_size) for _ in range(12)]
    for idx in batches[:6]:
        state, _ = B.update(state, B.gather([agent.buffer], [idx]), cfg)
    B.state_to_agents(state, [twin])
    assert twin.updates == 6
    assert float(twin.optimizer.state_dict()["state"][0]["step"]) == 6.0
    again = B.state_from_agents([twin])
    for a, b in zip(jax.tree_util.tree_leaves(state), jax.tree_util.tree_leaves(again),
                    strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    for idx in batches[6:]:
        feed(twin, idx)
        twin.update()
        state, _ = B.update(state, B.gather([agent.buffer], [idx]), cfg)
    assert_close_to_torch(host(state.params), twin.q, "after the round trip")
    assert_close_to_torch(host(state.target), twin.q_target, "target after the round trip")


def _seed0_after(n_seeds: int, updates: int, double: bool, dueling: bool,
                 scan: bool = False) -> dict:
    hp = TABLE_I.replace(target_update=7, max_grad_norm=0.5)
    agents = [filled(s, hp, double, dueling) for s in range(n_seeds)]
    state, cfg = B.state_from_agents(agents), B.config_of(agents[0])
    rngs = [np.random.default_rng([s, 9]) for s in range(n_seeds)]
    batches = [B.gather([a.buffer for a in agents],
                        [B.sample_indices(r, len(a.buffer), hp.batch_size)
                         for a, r in zip(agents, rngs, strict=True)])
               for _ in range(updates)]
    if scan:  # calls of 8 updates, batches (S, 8, B, ...)
        for i in range(0, updates, 8):
            chunk = batches[i:i + 8]
            per_seed = B.Batch(*(np.stack(x, axis=1) for x in zip(*chunk, strict=True)))
            state, _ = B.update_many(state, per_seed, cfg)
    else:
        for batch in batches:
            state, _ = B.update(state, batch, cfg)
    return host(state)._asdict()


@pytest.mark.parametrize(("double", "dueling", "scan"), [(False, False, True), (True, True, False)],
                         ids=["dqn-update_many", "d3qn-update"])
def test_a_seed_is_bit_identical_alone_or_with_companions(double, dueling, scan):
    updates = 32 if scan else 30  # update_many: 4 calls of 8
    alone = _seed0_after(1, updates, double, dueling, scan)
    batched = _seed0_after(5, updates, double, dueling, scan)
    again = _seed0_after(5, updates, double, dueling, scan)
    for a, b, c in zip(jax.tree_util.tree_leaves(alone), jax.tree_util.tree_leaves(batched),
                       jax.tree_util.tree_leaves(again), strict=True):
        assert np.array_equal(a, b)  # the companions (other inits, other batches) do not matter
        assert np.array_equal(b, c)  # run to run


def test_update_many_equals_the_loop_of_updates_to_float32_rounding():
    """K updates in one call (`update_many`) against K calls of `update`: another compiled
    program, so not bitwise (measured: 3e-8 after 8), but the same to float32 rounding."""
    loop = _seed0_after(3, 8, False, True)
    scan = _seed0_after(3, 8, False, True, scan=True)
    for a, b in zip(jax.tree_util.tree_leaves(loop), jax.tree_util.tree_leaves(scan),
                    strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-7)


def test_vmap_over_seeds_equals_the_map_to_float32_rounding():
    """`over_seeds="vmap"` (batched products: rounding that may depend on S) against the
    default `lax.map` over the seeds."""
    hp = TABLE_I.replace(target_update=3, max_grad_norm=0.5, loss="huber")
    agents = [filled(s, hp, double=True, dueling=True) for s in range(3)]
    state, cfg = B.state_from_agents(agents), B.config_of(agents[0])
    rngs = [np.random.default_rng([s, 1]) for s in range(3)]
    batches = B.gather([a.buffer for a in agents],
                       [np.stack([B.sample_indices(r, len(a.buffer), hp.batch_size)
                                  for _ in range(8)]) for a, r in zip(agents, rngs, strict=True)])
    assert batches.obs.shape == (3, 8, hp.batch_size, OBS_DIM)
    by_map, loss_map = B.update_many(state, batches, cfg)
    by_vmap, loss_vmap = B.update_many(state, batches, cfg, over_seeds="vmap")
    assert loss_map.shape == (3, 8)
    np.testing.assert_allclose(loss_vmap, loss_map, rtol=1e-5)
    for a, b in zip(jax.tree_util.tree_leaves(by_map), jax.tree_util.tree_leaves(by_vmap),
                    strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-5, atol=3e-6)
    with pytest.raises(ValueError, match="over_seeds"):
        B.update(state, B.gather([a.buffer for a in agents], [np.arange(32)] * 3), cfg,
                 over_seeds="pmap")


def test_config_of_refuses_an_adam_it_does_not_implement():
    agent = filled(0, TABLE_I.replace(buffer_size=64))
    agent.optimizer.param_groups[0]["weight_decay"] = 1e-4
    with pytest.raises(ValueError, match="weight decay"):
        B.config_of(agent)
