"""S DQN agents learning through one JAX call per vector step (`agents.batched`'s update).

`JaxGroup(agents)` stands for S torch `DQNAgent`s of one method and hyperparameters in a
training group (`runs.train.train_group` with ``update="jax"``): it keeps their networks, target
networks and Adam's state stacked in JAX, and per vector step

* `explore`: each seed's actions as `DQNAgent.explore` gives them, in its order of draws from
  the seed's own generator (uniform while it warms up; else epsilon-greedy: ``random(n)`` then
  ``integers(n)``), the greedy actions of every seed from one JAX call (``lax.map`` over seeds);
* `observe`: each seed's transitions into its own replay memory, its due updates' batches drawn
  from its own generator in `DQNAgent.update`'s order, then one `batched.update_many` over the
  seeds that have updates due (with Table I every seed past its warm-up has `num_envs` of them).

A seed's numbers do not depend on its companions (``lax.map``: one compiled body per seed
whatever S; tests/agents/test_jax_group.py). They equal the torch update's to float32 rounding
only: past the first updates a run's trajectory is its own (docs/agents.md, "The batched
update"). `sync(k)` writes seed k's state back into its torch agent, which checkpoints and saves
in today's layout.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from socialdrive.agents import batched
from socialdrive.agents.batched import BatchedState, UpdateConfig
from socialdrive.agents.dqn import DQNAgent

jax = batched.jax
jnp = batched.jnp


def _greedy(params, obs, cfg: UpdateConfig):
    """(S, n) greedy actions of S seeds on their (S, n, d) observations (first maximum)."""
    def one(a):
        return jnp.argmax(batched.q_values(a[0], a[1], cfg), axis=1)
    return batched.lax.map(one, (params, obs))


greedy = jax.jit(_greedy, static_argnames=("cfg",))


class JaxGroup:
    """S `DQNAgent`s (one method, one set of hyperparameters) learning in one JAX call."""

    def __init__(self, agents: Sequence[DQNAgent]) -> None:
        self.agents = list(agents)
        if not self.agents or not all(isinstance(a, DQNAgent) for a in self.agents):
            raise ValueError("the JAX update trains DQN agents (the DQN family) only")
        self.cfg = batched.config_of(self.agents[0])
        if any(batched.config_of(a) != self.cfg for a in self.agents[1:]):
            raise ValueError("the agents of a JAX group must share their hyperparameters")
        self.state: BatchedState = batched.state_from_agents(self.agents)

    @property
    def size(self) -> int:
        return len(self.agents)

    def explore(self, obs: np.ndarray, live: Sequence[int]) -> list[np.ndarray]:
        """The actions of the seeds `live` on their observations `obs` (S, n, ...): seed k's as
        `agents[k].explore(obs[k])` draws them (the greedy ones from the JAX networks)."""
        agents = self.agents
        obs = np.asarray(obs).reshape(obs.shape[0], obs.shape[1], -1)
        need = [k for k in live if not agents[k].exploring_uniformly]
        g = np.asarray(greedy(self.state.params, jnp.asarray(obs, jnp.float32), self.cfg)) \
            if need else None
        out = []
        for k in live:
            a = agents[k]
            n = obs.shape[1]
            if a.exploring_uniformly:
                out.append(a.rng.integers(0, a.n_actions, size=n))
            else:
                out.append(a._epsilon_greedy(g[k], a.hp.epsilon))
        return out

    def observe(self, live: Sequence[int], obs, actions, rewards, next_obs, terminated,
                truncated=None) -> None:
        """Seed `live[i]`'s transitions (obs[i], actions[i], ...: one vector step of its envs)
        into its replay memory; then every due update of every seed, in one call per count.
        (`truncated`, as `DQNAgent.observe` takes it, changes nothing: a truncation is stored as
        not terminated.)"""
        due: dict[int, list[int]] = {}
        for i, k in enumerate(live):
            a = self.agents[k]
            a.buffer.add(obs[i], actions[i], rewards[i], next_obs[i], terminated[i])
            a.transitions += int(np.asarray(actions[i]).reshape(-1).shape[0])
            if a.transitions < a.hp.learning_starts or len(a.buffer) < a.hp.batch_size:
                continue
            todo = int((a.transitions - a.hp.learning_starts) * a.hp.updates_per_transition) \
                - a.updates
            if todo > 0:
                due.setdefault(todo, []).append(k)
        for count, seeds in due.items():
            self._update(seeds, count)

    def _update(self, seeds: list[int], count: int) -> None:
        agents = [self.agents[k] for k in seeds]
        indices = [np.stack([batched.sample_indices(a.rng, len(a.buffer), a.hp.batch_size)
                             for _ in range(count)]) for a in agents]
        batch = batched.gather([a.buffer for a in agents], indices)
        everyone = seeds == list(range(self.size))
        sub = self.state if everyone else jax.tree_util.tree_map(
            lambda x: x[np.asarray(seeds)], self.state)
        new, _ = batched.update_many(sub, batch, self.cfg)
        if everyone:
            self.state = new
        else:
            idx = np.asarray(seeds)
            self.state = jax.tree_util.tree_map(lambda full, s: full.at[idx].set(s),
                                                self.state, new)
        for a in agents:
            a.updates += count

    def sync(self, k: int) -> None:
        """Seed k's networks, target network, Adam's state and update count into its agent."""
        one = jax.tree_util.tree_map(lambda x: x[k:k + 1], self.state)
        batched.state_to_agents(one, [self.agents[k]])


__all__ = ["JaxGroup", "greedy"]
