"""The DQN update of `DQNAgent.update`, in JAX, over S seeds at once (docs/agents.md, "The
batched update").

Pure functions over a `BatchedState` whose every array has a leading seed axis S: the Q network
(`socialdrive.agents.networks.QNetwork`'s architecture and parameter layout: the same
``state_dict`` names, a Linear's weight as (out, in)), the TD target (plain or Double DQN), the
loss (squared error or Huber = torch's ``smooth_l1_loss`` with beta 1), the gradient clip of
``torch.nn.utils.clip_grad_norm_``, the step of ``torch.optim.Adam`` with `DQNAgent`'s settings,
and the target copy every ``target_update`` updates. One seed's update is written once
(`update_one`); `update` is one update of every seed, `update_many` K updates of every seed in
a row (``lax.scan``), both jitted. Over the seeds they run ``lax.map`` (``over_seeds="map"``,
the default: one compiled loop body, the same for every S, so that a seed's numbers cannot
depend on its companions) or ``jax.vmap`` (``over_seeds="vmap"``: batched matrix products,
somewhat cheaper at S = 5-10, but a seed's rounding depends on S; docs/agents.md, "The batched
update").

`state_from_agents` / `state_to_agents` convert between S torch `DQNAgent`s (networks, target
network, Adam's state, update counter) and the stacked state, so that checkpoints and
``policy.pt`` keep the torch layout.

Importing this module sets XLA's CPU flags (`XLA_CPU_FLAGS`), which XLA reads once, when
JAX's CPU backend starts: import it before anything else starts JAX.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

#: XLA's CPU flags: Eigen's matrix products (those XLA does not hand to YNNPACK) on the calling
#: thread only, so that their sums are not split by the size of a thread pool. (The often quoted
#: ``intra_op_parallelism_threads=1`` is not an XLA flag: a token without ``--`` is ignored.)
#: YNNPACK, jaxlib 0.10.2's default for the matrix products, stays on: with
#: ``over_seeds="map"`` every seed runs the same compiled products whatever S. Under
#: ``over_seeds="vmap"`` its batched products round seed 0 differently for S = 1 and S = 5
#: (~5e-6 apart after 30 updates); ``--xla_cpu_experimental_ynn_fusion_type=`` (empty: no
#: YNNPACK) makes vmap seed-independent too, but slower: `bench update`'s speedup over torch at
#: S = 10 fell from 2.3 to 1.4 (each a ratio within its own run, on a loaded machine).
XLA_CPU_FLAGS = ("--xla_cpu_multi_thread_eigen=false",)


def _set_xla_flags() -> None:
    flags = os.environ.get("XLA_FLAGS", "").split()
    names = {f.split("=", 1)[0] for f in flags}
    flags += [f for f in XLA_CPU_FLAGS if f.split("=", 1)[0] not in names]
    os.environ["XLA_FLAGS"] = " ".join(flags)


_set_xla_flags()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from jax import lax  # noqa: E402

jax.config.update("jax_enable_x64", False)  # float32 throughout, as the torch networks

if TYPE_CHECKING:
    from socialdrive.agents.dqn import DQNAgent

Params = dict[str, jax.Array]


class BatchedState(NamedTuple):
    """S seeds' learning state; every leaf has a leading seed axis S.

    ``params``/``target``/``exp_avg``/``exp_avg_sq`` map `QNetwork`'s ``state_dict`` names to
    arrays (S, *torch shape); ``step`` is Adam's step count (float32, as torch keeps it),
    ``updates`` `DQNAgent.updates` (the target copy's clock).
    """

    params: Params
    target: Params
    exp_avg: Params
    exp_avg_sq: Params
    step: jax.Array  # (S,) float32
    updates: jax.Array  # (S,) int32


class Batch(NamedTuple):
    """Transitions, (S, B, ...) for `update`, (S, K, B, ...) for `update_many`."""

    obs: jax.Array
    actions: jax.Array
    rewards: jax.Array
    next_obs: jax.Array
    terminated: jax.Array


@dataclass(frozen=True)
class UpdateConfig:
    """Everything the update reads besides the state and the batch (static under jit)."""

    gamma: float
    lr: float
    max_grad_norm: float
    loss: str  # "mse" | "huber"
    target_update: int
    double: bool = False
    dueling: bool = False
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8
    n_hidden: int = 2  # the trunk's Linear layers (trunk.0, trunk.2, ...)

    def __post_init__(self) -> None:
        if self.loss not in ("mse", "huber"):
            raise ValueError(f"loss={self.loss!r}: must be 'mse' or 'huber'")
        if self.target_update < 1 or self.n_hidden < 1:
            raise ValueError("target_update and n_hidden must be positive")


def config_of(agent: DQNAgent) -> UpdateConfig:
    """The `UpdateConfig` of `agent`: its hyperparameters, flags and Adam's settings.

    Raises:
        ValueError: when Adam is set in a way this update does not implement (weight decay,
            amsgrad, maximize, several parameter groups).
    """
    groups = agent.optimizer.param_groups
    if len(groups) != 1:
        raise ValueError(f"{len(groups)} optimizer parameter groups; the batched update has one")
    g = groups[0]
    if g["weight_decay"] != 0 or g["amsgrad"] or g["maximize"]:
        raise ValueError("Adam with weight decay, amsgrad or maximize: not implemented here")
    hp = agent.hp
    return UpdateConfig(gamma=float(hp.gamma), lr=float(g["lr"]),
                        max_grad_norm=float(hp.max_grad_norm), loss=hp.loss,
                        target_update=int(hp.target_update), double=agent.double,
                        dueling=agent.dueling, beta1=float(g["betas"][0]),
                        beta2=float(g["betas"][1]), eps=float(g["eps"]),
                        n_hidden=len(hp.hidden))


# ---------------------------------------------------------------- one seed (mapped below)
def _linear(p: Mapping[str, jax.Array], name: str, x: jax.Array) -> jax.Array:
    return x @ p[f"{name}.weight"].T + p[f"{name}.bias"]


def q_values(p: Mapping[str, jax.Array], obs: jax.Array, cfg: UpdateConfig) -> jax.Array:
    """`QNetwork.forward` for one seed: (B, obs_dim) -> (B, n_actions)."""
    z = obs
    for i in range(cfg.n_hidden):
        z = jax.nn.relu(_linear(p, f"trunk.{2 * i}", z))
    if not cfg.dueling:
        return _linear(p, "head", z)
    # V and A as one product with the stacked weights [value; advantage]: the backward pass is
    # then one (B, 1 + n) x (1 + n, hidden) product, where two would give a (B, 1) x (1, hidden)
    # outer product that XLA fuses into the bias gradient's sum, under vmap rounded differently
    # for S = 1 and S > 1 (3e-9 in trunk.2.bias, measured)
    w = jnp.concatenate([p["value.weight"], p["advantage.weight"]])
    b = jnp.concatenate([p["value.bias"], p["advantage.bias"]])
    va = z @ w.T + b
    v, a = va[:, :1], va[:, 1:]
    return v + a - a.mean(axis=-1, keepdims=True)


def td_target(p: Params, target: Params, rewards: jax.Array, next_obs: jax.Array,
              terminated: jax.Array, cfg: UpdateConfig) -> jax.Array:
    """`DQNAgent.td_target` for one seed (no gradient flows through it)."""
    q_next_target = q_values(target, next_obs, cfg)
    if cfg.double:
        a_next = jnp.argmax(q_values(p, next_obs, cfg), axis=1)
        q_next = jnp.take_along_axis(q_next_target, a_next[:, None], axis=1)[:, 0]
    else:
        q_next = q_next_target.max(axis=1)
    y = rewards + cfg.gamma * (1.0 - terminated) * q_next
    return lax.stop_gradient(y)


def td_loss(p: Params, target: Params, batch: Batch, cfg: UpdateConfig) -> jax.Array:
    """`DQNAgent.td_loss` for one seed: mean squared error or mean Huber (beta 1)."""
    y = td_target(lax.stop_gradient(p), target, batch.rewards, batch.next_obs,
                  batch.terminated, cfg)
    q = jnp.take_along_axis(q_values(p, batch.obs, cfg), batch.actions[:, None], axis=1)[:, 0]
    d = q - y
    if cfg.loss == "mse":
        return jnp.mean(d * d)
    ad = jnp.abs(d)
    return jnp.mean(jnp.where(ad < 1.0, 0.5 * d * d, ad - 0.5))


def clip_grads(grads: Params, max_norm: float) -> tuple[Params, jax.Array]:
    """``torch.nn.utils.clip_grad_norm_``: the 2-norm of the per-parameter 2-norms; every
    gradient times min(1, max_norm / (norm + 1e-6)); returns the clipped grads and the norm."""
    norms = jnp.stack([jnp.sqrt(jnp.sum(g * g)) for g in grads.values()])
    total = jnp.sqrt(jnp.sum(norms * norms))
    coef = jnp.minimum(max_norm / (total + 1e-6), 1.0)
    return {k: g * coef for k, g in grads.items()}, total


def adam_step(p: Params, grads: Params, m: Params, v: Params, step: jax.Array,
              cfg: UpdateConfig) -> tuple[Params, Params, Params, jax.Array]:
    """One step of torch's Adam (no weight decay, no amsgrad), in the order of its fused CPU
    kernel: m = b1 m + (1 - b1) g; v = b2 v + (1 - b2) g^2;
    p -= (lr / (1 - b1^t)) m / (sqrt(v) / sqrt(1 - b2^t) + eps).

    The bias corrections 1 - b^t are computed as -expm1(t log b), log b in float64, (float32 to an ulp or two;
    torch computes them in float64 and rounds them to float32)."""
    step = step + 1.0
    bc1 = -jnp.expm1(step * math.log(cfg.beta1))
    bc2 = -jnp.expm1(step * math.log(cfg.beta2))
    step_size = cfg.lr / bc1
    bc2_sqrt = jnp.sqrt(bc2)
    c1, c2 = 1.0 - cfg.beta1, 1.0 - cfg.beta2
    new_p, new_m, new_v = {}, {}, {}
    for k, g in grads.items():
        mk = m[k] * cfg.beta1 + g * c1
        vk = v[k] * cfg.beta2 + g * g * c2
        denom = jnp.sqrt(vk) / bc2_sqrt + cfg.eps
        new_p[k] = p[k] - step_size * mk / denom
        new_m[k], new_v[k] = mk, vk
    return new_p, new_m, new_v, step


def update_one(state: BatchedState, batch: Batch,
               cfg: UpdateConfig) -> tuple[BatchedState, jax.Array]:
    """`DQNAgent.update` for one seed (state and batch without the seed axis): loss, gradient,
    clip, Adam, and the target copy when the update count reaches a multiple of
    ``target_update``. Returns the new state and the loss (before the step)."""
    loss, grads = jax.value_and_grad(td_loss)(state.params, state.target, batch, cfg)
    grads, _ = clip_grads(grads, cfg.max_grad_norm)
    params, m, v, step = adam_step(state.params, grads, state.exp_avg, state.exp_avg_sq,
                                   state.step, cfg)
    updates = state.updates + 1
    copy = updates % cfg.target_update == 0
    target = {k: jnp.where(copy, params[k], state.target[k]) for k in params}
    return BatchedState(params, target, m, v, step, updates), loss


OVER_SEEDS = ("map", "vmap")


def _over_seeds(fn, over_seeds: str):
    """`fn` over a leading seed axis of all its arguments: lax.map or jax.vmap."""
    if over_seeds == "vmap":
        return jax.vmap(fn)
    if over_seeds != "map":
        raise ValueError(f"over_seeds={over_seeds!r}: must be one of {OVER_SEEDS}")
    return lambda *args: lax.map(lambda a: fn(*a), args)


def _update(state: BatchedState, batch: Batch, cfg: UpdateConfig, over_seeds: str = "map"):
    return _over_seeds(lambda s, b: update_one(s, b, cfg), over_seeds)(state, batch)


def _update_many(state: BatchedState, batches: Batch, cfg: UpdateConfig,
                 over_seeds: str = "map"):
    def seed(s: BatchedState, bs: Batch):
        return lax.scan(lambda c, b: update_one(c, b, cfg), s, bs)
    return _over_seeds(seed, over_seeds)(state, batches)


#: One update of every seed: (state, batch (S, B, ...), cfg) -> (state, losses (S,)).
update = jax.jit(_update, static_argnames=("cfg", "over_seeds"))
#: K updates of every seed: (state, batches (S, K, B, ...), cfg) -> (state, losses (S, K)).
update_many = jax.jit(_update_many, static_argnames=("cfg", "over_seeds"))


# ---------------------------------------------------------------- batches
def sample_indices(rng: np.random.Generator, size: int, batch_size: int) -> np.ndarray:
    """The indices `ReplayBuffer.sample` draws (the same call on the same generator)."""
    return rng.integers(0, size, size=batch_size)


def gather(buffers: Sequence[Any], indices: Sequence[np.ndarray]) -> Batch:
    """Seed s's transitions at `indices[s]` from `buffers[s]` (`ReplayBuffer`s), stacked
    (S, B, ...) as numpy arrays in the dtypes of `ReplayBuffer.sample` (actions as int32);
    with `indices[s]` of shape (K, B): (S, K, B, ...), `update_many`'s batches."""
    def stack(name: str, dtype=None) -> np.ndarray:
        return np.stack([getattr(b, name)[i] for b, i in zip(buffers, indices, strict=True)]
                        ).astype(dtype or np.float32, copy=False)
    return Batch(stack("obs"), stack("actions", np.int32), stack("rewards"),
                 stack("next_obs"), stack("terminated"))


# ---------------------------------------------------------------- torch <-> stacked state
def _stack(dicts: Sequence[Mapping[str, Any]]) -> Params:
    return {k: jnp.asarray(np.stack([np.asarray(d[k].detach().cpu().numpy(), np.float32)
                                     for d in dicts])) for k in dicts[0]}


def state_from_agents(agents: Sequence[DQNAgent]) -> BatchedState:
    """The stacked state of S torch agents: networks, target networks, Adam's moments and step
    (zeros before the first step), update counters. The agents must share one architecture."""
    import torch

    if not agents:
        raise ValueError("no agents")
    names = list(agents[0].q.state_dict())
    for a in agents:
        if list(a.q.state_dict()) != names or a.dueling != agents[0].dueling:
            raise ValueError("the agents do not share one architecture")
    q = [a.q.state_dict() for a in agents]
    m, v, steps = [], [], []
    for a, qd in zip(agents, q, strict=True):
        params = list(a.q.parameters())
        st = [a.optimizer.state.get(p, {}) for p in params]
        if any("step" in s for s in st) and not all("step" in s for s in st):
            raise ValueError("Adam has stepped some parameters and not others")
        m.append({k: s["exp_avg"] if s else torch.zeros_like(qd[k])
                  for k, s in zip(names, st, strict=True)})
        v.append({k: s["exp_avg_sq"] if s else torch.zeros_like(qd[k])
                  for k, s in zip(names, st, strict=True)})
        steps.append(float(st[0]["step"]) if st[0] else 0.0)
    return BatchedState(_stack(q), _stack([a.q_target.state_dict() for a in agents]),
                        _stack(m), _stack(v), jnp.asarray(steps, jnp.float32),
                        jnp.asarray([a.updates for a in agents], jnp.int32))


def state_to_agents(state: BatchedState, agents: Sequence[DQNAgent]) -> None:
    """Write seed s of `state` into `agents[s]` (in place): q, q_target, Adam's state (its
    torch layout: ``step`` a float32 tensor, the moments per parameter), ``updates``."""
    import torch

    n = int(state.step.shape[0])
    if len(agents) != n:
        raise ValueError(f"{len(agents)} agents for a state of {n} seeds")
    host = jax.tree_util.tree_map(np.asarray, state)
    for s, a in enumerate(agents):
        def seed(d: Params, s: int = s) -> dict[str, Any]:
            return {k: torch.from_numpy(np.array(x[s])) for k, x in d.items()}
        a.q.load_state_dict(seed(host.params))
        a.q_target.load_state_dict(seed(host.target))
        opt = a.optimizer.state_dict()
        names = list(a.q.state_dict())
        ids = opt["param_groups"][0]["params"]
        if float(host.step[s]) > 0:
            m, v = seed(host.exp_avg), seed(host.exp_avg_sq)
            opt["state"] = {i: {"step": torch.tensor(float(host.step[s]), dtype=torch.float32),
                                "exp_avg": m[k], "exp_avg_sq": v[k]}
                            for i, k in zip(ids, names, strict=True)}
        else:
            opt["state"] = {}
        a.optimizer.load_state_dict(opt)
        a.updates = int(host.updates[s])
