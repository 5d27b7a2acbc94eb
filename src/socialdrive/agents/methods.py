"""The methods of Table II (and the ablations) as configurations of two algorithms.

A method is an algorithm (`dqn` or `a2c`), its flags, and the observation it sees
(`observation`: "kinematics" for the baselines, "intention" for DQN-YI: the same kinematics plus
P(yield); the ablations add "history" and "oracle"; "intention-ngsim" and "intention-res" are
"intention" with another model: the NGSIM one, a paper+res one with RES online).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from socialdrive.agents.a2c import A2CAgent
from socialdrive.agents.base import Agent
from socialdrive.agents.dqn import DQNAgent
from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.agents.persistence import load_payload, require

ALGORITHMS: dict[str, type[Agent]] = {"dqn": DQNAgent, "a2c": A2CAgent}


@dataclass(frozen=True)
class Method:
    name: str
    algo: str
    flags: dict[str, Any] = field(default_factory=dict)
    observation: str = "kinematics"


#: Table II's six methods, in the paper's order
PAPER_METHODS: tuple[Method, ...] = (
    Method("A2C", "a2c"),
    Method("DQN", "dqn"),
    Method("D3QN", "dqn", {"double": True, "dueling": True}),
    Method("Double DQN", "dqn", {"double": True}),
    Method("Dueling DQN", "dqn", {"dueling": True}),
    Method("DQN-YI", "dqn", observation="intention"),
)
#: beyond the paper (results/ablations.md)
ABLATIONS: tuple[Method, ...] = (
    Method("DQN-history", "dqn", observation="history"),
    Method("DQN-oracle", "dqn", observation="oracle"),
    Method("DQN-YI-ngsim", "dqn", observation="intention-ngsim"),
)
#: the protocol arms beyond the paper and the ablations: DQN-YI whose network also has
#: the RES node (`paper+res`; the model fitted on the preset's recordings, by default the
#: packaged `interactive_res`), RES computed online (docs/agents.md "DQN-YI with RES
#: online")
EXTENSIONS: tuple[Method, ...] = (
    Method("DQN-YI+RES", "dqn", observation="intention-res"),
)
METHODS: dict[str, Method] = {m.name: m for m in PAPER_METHODS + ABLATIONS + EXTENSIONS}


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    return METHODS[name]


def make_agent(method: str | Method, obs_shape: tuple[int, ...], n_actions: int,
               hp: Hyperparams = TABLE_I, seed: int = 0) -> Agent:
    m = get_method(method) if isinstance(method, str) else method
    agent = ALGORITHMS[m.algo](obs_shape, n_actions, hp, seed, **m.flags)
    agent.method = m.name
    return agent


def load_agent(path: str | os.PathLike[str]) -> Agent:
    """Rebuild the agent saved by `Agent.save` or `Agent.checkpoint` (its policy only)."""
    data = load_payload(path)
    algo = require(data, "algo", path)
    if algo not in ALGORITHMS:
        raise ValueError(f"{path}: unknown algorithm {algo!r}; known: {', '.join(ALGORITHMS)}")
    hp = Hyperparams.from_dict(require(data, "hyperparams", path), source=str(path))
    flags = dict(require(data, "flags", path))
    agent = ALGORITHMS[algo](tuple(require(data, "obs_shape", path)),
                             int(require(data, "n_actions", path)), hp,
                             int(data.get("seed", 0)), **flags)
    agent.load_policy(data, str(path))
    return agent


def check_policy_method(agent: Agent, method: str | Method, path: str | os.PathLike[str],
                        obs_shape: tuple[int, ...] | None = None) -> None:
    """ValueError naming `path` when the policy in it is not one of `method`: another method
    recorded in the file (when the file records one), another algorithm or flags, or (given
    `obs_shape`, the method's observation) another observation."""
    m = get_method(method) if isinstance(method, str) else method
    if agent.method is not None and agent.method != m.name:
        raise ValueError(f"{path}: a policy of {agent.method}, not of --method {m.name}; pass "
                         f"--method {agent.method!r}")
    flags = {k: bool(agent.flags.get(k, False)) for k in set(agent.flags) | set(m.flags)}
    want = {k: bool(m.flags.get(k, False)) for k in flags}
    if agent.algo != m.algo or flags != want:
        fits = [x.name for x in METHODS.values() if x.algo == agent.algo
                and all(bool(x.flags.get(k, False)) == v for k, v in flags.items())]
        raise ValueError(f"{path}: a {_describe(agent.algo, flags)} policy, but --method "
                         f"{m.name} is {_describe(m.algo, want)}; this policy fits --method "
                         f"{' or '.join(fits) or '(none)'}")
    if obs_shape is not None and tuple(obs_shape) != agent.obs_shape:
        raise ValueError(f"{path}: the policy sees observations of shape {agent.obs_shape}, "
                         f"--method {m.name} gives {tuple(obs_shape)}: a policy of another "
                         f"method")


def _describe(algo: str, flags: dict[str, bool]) -> str:
    on = [k for k, v in sorted(flags.items()) if v]
    return algo + (f" ({', '.join(on)})" if on else "")
