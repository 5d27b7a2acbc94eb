"""The methods of Table II (and the ablations) as configurations of two algorithms.

A method is an algorithm (`dqn` or `a2c`), its flags, and the observation it sees, an explicit
`ObservationSpec`: its kind (`ObservationKind`: KINEMATICS for the baselines, INTENTION for
DQN-YI, the same kinematics plus P(yield); the ablations add HISTORY and ORACLE, the extensions
BELIEF, P(yield) from the belief filter) and, for an
intention observation, the feature set of the model it needs (the network's evidence nodes,
`socialdrive.features`) and the packaged model it uses without one.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any

from socialdrive.agents.hyperparams import TABLE_I, Hyperparams
from socialdrive.features.evidence import DEFAULT_FEATURE_SET, feature_names

if TYPE_CHECKING:
    from socialdrive.agents.base import Agent

#: the algorithms a method is a configuration of (key -> the Agent class's module and name,
#: imported when an agent is made: the table itself imports no torch)
ALGORITHMS: dict[str, tuple[str, str]] = {"dqn": ("socialdrive.agents.dqn", "DQNAgent"),
                                          "a2c": ("socialdrive.agents.a2c", "A2CAgent")}


def algorithm(key: str) -> type[Agent]:
    """The Agent class of an algorithm key of `ALGORITHMS`."""
    import importlib

    module, name = ALGORITHMS[key]
    return getattr(importlib.import_module(module), name)


class ObservationKind(Enum):
    """What a method's observation adds to the flat Kinematics matrix."""

    KINEMATICS = "kinematics"  # nothing (the baselines)
    INTENTION = "intention"  # P(yield) of each TV, from an intention model
    BELIEF = "belief"  # P(yield) of each TV, from the belief filter (socialdrive.sim.belief)
    HISTORY = "history"  # the last few Kinematics observations
    ORACLE = "oracle"  # each TV's true intention


@dataclass(frozen=True)
class ObservationSpec:
    """The observation of a method.

    Attributes:
        kind: see `ObservationKind`.
        feature_set: INTENTION only: the feature set (`socialdrive.features.feature_sets`)
            the intention model must have; its features are computed online.
        default_model: INTENTION only: the packaged model (`socialdrive.intent.default_models`)
            used when none is given.
        aligned: INTENTION, BELIEF and ORACLE only: the intention inputs per Kinematics row.
    """

    kind: ObservationKind = ObservationKind.KINEMATICS
    feature_set: str | None = None
    default_model: str | None = None
    #: INTENTION, BELIEF and ORACLE: the intention inputs follow the Kinematics rows (a flag
    #: and the value per row) instead of the TVs' stream order (`observations.align_to_rows`)
    aligned: bool = False

    def __post_init__(self) -> None:
        intention = self.kind is ObservationKind.INTENTION
        if intention and (self.feature_set is None or self.default_model is None):
            raise ValueError("an intention observation needs a feature_set and a default_model")
        if not intention and (self.feature_set is not None or self.default_model is not None):
            raise ValueError(f"a {self.kind.value} observation has no feature_set or model")
        if intention:
            feature_names(self.feature_set, "ObservationSpec feature_set")
        if self.aligned and self.kind not in (ObservationKind.INTENTION, ObservationKind.BELIEF,
                                              ObservationKind.ORACLE):
            raise ValueError(f"a {self.kind.value} observation has no intention inputs to align")

    @property
    def sees_intention(self) -> bool:
        """True when the observation carries P(yield) (it needs an intention model)."""
        return self.kind is ObservationKind.INTENTION

    @property
    def shows_p_yield(self) -> bool:
        """True when the observation ends with P(yield) of each TV (INTENTION, BELIEF)."""
        return self.kind in (ObservationKind.INTENTION, ObservationKind.BELIEF)

    @property
    def features(self) -> tuple[str, ...]:
        """The evidence its model's network has (empty without an intention model)."""
        return feature_names(self.feature_set, "feature_set") if self.sees_intention else ()


KINEMATICS = ObservationSpec()


def intention(feature_set: str = DEFAULT_FEATURE_SET, default_model: str = "sim"
              ) -> ObservationSpec:
    """An intention observation: P(yield) from a model of `feature_set`."""
    return ObservationSpec(ObservationKind.INTENTION, feature_set, default_model)


@dataclass(frozen=True)
class Method:
    name: str
    algo: str
    flags: dict[str, Any] = field(default_factory=dict)
    observation: ObservationSpec = KINEMATICS


#: Table II's six methods, in the paper's order
PAPER_METHODS: tuple[Method, ...] = (
    Method("A2C", "a2c"),
    Method("DQN", "dqn"),
    Method("D3QN", "dqn", {"double": True, "dueling": True}),
    Method("Double DQN", "dqn", {"double": True}),
    Method("Dueling DQN", "dqn", {"dueling": True}),
    Method("DQN-YI", "dqn", observation=intention(DEFAULT_FEATURE_SET, "sim")),
)
#: beyond the paper (results/ablations.md)
ABLATIONS: tuple[Method, ...] = (
    Method("DQN-history", "dqn", observation=ObservationSpec(ObservationKind.HISTORY)),
    Method("DQN-oracle", "dqn", observation=ObservationSpec(ObservationKind.ORACLE)),
    Method("DQN-YI-ngsim", "dqn", observation=intention(DEFAULT_FEATURE_SET, "ngsim")),
)
#: the pre-registered protocol's arms beyond the paper and the ablations: DQN-YI whose network
#: also has the RES node (`paper+res`; the model fitted on the preset's recordings, by default
#: the packaged `interactive_res`), RES computed online (docs/agents.md "DQN-YI with RES
#: online")
EXTENSIONS: tuple[Method, ...] = (
    Method("DQN-YI+RES", "dqn", observation=intention("paper+res", "interactive_res")),
    # the intention inputs aligned with the Kinematics rows (a flag and the value per row),
    # for a stream of TVs (docs/agents.md, "Intention inputs aligned with the rows")
    Method("DQN-YI-aligned", "dqn", observation=ObservationSpec(
        ObservationKind.INTENTION, DEFAULT_FEATURE_SET, "sim", aligned=True)),
    Method("DQN-oracle-aligned", "dqn", observation=ObservationSpec(
        ObservationKind.ORACLE, aligned=True)),
    # P(yield) of each TV from the belief filter instead of the network, in the same place
    # (docs/agents.md, "DQN-YI-belief")
    Method("DQN-YI-belief", "dqn", observation=ObservationSpec(ObservationKind.BELIEF)),
    Method("DQN-YI-belief-aligned", "dqn", observation=ObservationSpec(
        ObservationKind.BELIEF, aligned=True)),
)
METHODS: dict[str, Method] = {m.name: m for m in PAPER_METHODS + ABLATIONS + EXTENSIONS}


def method_of_feature_set(feature_set: str) -> Method | None:
    """The first method whose intention observation has this feature set (None if none)."""
    return next((m for m in METHODS.values() if m.observation.sees_intention
                 and m.observation.feature_set == feature_set), None)


def get_method(name: str) -> Method:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; known: {', '.join(METHODS)}")
    return METHODS[name]


def make_agent(method: str | Method, obs_shape: tuple[int, ...], n_actions: int,
               hp: Hyperparams = TABLE_I, seed: int = 0) -> Agent:
    m = get_method(method) if isinstance(method, str) else method
    agent = algorithm(m.algo)(obs_shape, n_actions, hp, seed, **m.flags)
    agent.method = m.name
    return agent


def load_agent(path: str | os.PathLike[str]) -> Agent:
    """Rebuild the agent saved by `Agent.save` or `Agent.checkpoint` (its policy only)."""
    from socialdrive.agents.persistence import load_payload, require

    data = load_payload(path)
    algo = require(data, "algo", path)
    if algo not in ALGORITHMS:
        raise ValueError(f"{path}: unknown algorithm {algo!r}; known: {', '.join(ALGORITHMS)}")
    hp = Hyperparams.from_dict(require(data, "hyperparams", path), source=str(path))
    flags = dict(require(data, "flags", path))
    agent = algorithm(algo)(tuple(require(data, "obs_shape", path)),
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
