"""An evidence feature of the intention model, and the one registry of them.

An :class:`EvidenceFeature` is everything the package needs to know about one evidence node of
the Bayesian network: its name (a column of the frames table, a node of the network), its
physical range and unit, the interaction-state keys it reads online, and two functions that
compute it:

* ``trajectory(rec)``: over a recorded interaction, ``rec`` a mapping of series over frames,
  each of shape (T,) (:data:`RECORDED_SERIES`; the recorders of the simulator and the NGSIM
  pipeline build it, :func:`trajectory_values` runs the features on it);
* ``step(state)``: online, from the simulator's interaction state of one policy step (the keys
  of ``interaction_state()`` on both backends, broadcasting: (N,) for one TV, (N, k) for a
  stream), :func:`step_values`.

The two agree: at every frame t >= 1 of a recording that starts at the episode's first frame,
``step`` on the state of frame t equals ``trajectory`` at t (tests/features/ checks it on both
simulator backends).

The registry (:func:`register`, :func:`get_feature`) holds every feature the package knows;
:mod:`socialdrive.features.registry` registers the built-in ones (the paper's SVO, RA, RV, RD
and the extension RES).  Everything that lists features is derived from it: the paper's
:data:`~socialdrive.features.registry.FEATURES`, :data:`EVIDENCE_RANGE`,
:data:`EVIDENCE_UNITS`, the named feature sets (:data:`FEATURE_SETS`: ``paper``, and
``paper+<name>`` for each registered feature beyond the paper's) and the CLI's help texts.

State keys and recorded series share their names: ``<key>_prev`` of a state is the previous
frame of the series ``<key>``, and ``tv_v0`` (the TV's speed at the episode's first frame) is
the first frame of ``tv_v`` (:func:`recorded_series`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: The series of a recorded interaction a feature may read, over frames (T,) each: the AV's
#: and the TV's longitudinal position (m), speed (m/s) and applied longitudinal acceleration
#: (m/s^2), then the TV's lane leader (:data:`LEADER_SERIES`).
KINEMATIC_SERIES: tuple[str, ...] = ("av_x", "av_v", "av_a", "tv_x", "tv_v", "tv_a")
#: The TV's lane leader per frame: 1/True where it has one (else 0/False), the gap (leader x
#: minus TV x, m) and the leader's speed (m/s), NaN without a leader or where it is unknown.
LEADER_SERIES: tuple[str, ...] = ("tv_has_leader", "tv_leader_gap", "tv_leader_v")
RECORDED_SERIES: tuple[str, ...] = (*KINEMATIC_SERIES, *LEADER_SERIES)
#: The online state key of the TV's speed at the episode's first frame (series ``tv_v``'s
#: first frame in a recording).
FIRST_SPEED_KEY = "tv_v0"
_PREV = "_prev"

#: The feature set of the paper's four features (the default everywhere).
DEFAULT_FEATURE_SET = "paper"

Series = Mapping[str, np.ndarray]
State = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class EvidenceFeature:
    """One evidence node of the intention model (see the module docstring).

    Attributes:
        name: the node's and the frames-table column's name, e.g. ``"RD"``.
        range: (low, high) of its physical values; a value outside is refused as evidence.
        unit: its unit, e.g. ``"m"``.
        description: one line for help texts.
        state_keys: the interaction-state keys ``step`` reads.
        trajectory: (recorded series over frames) -> (T,) float array.
        step: (interaction state of a step) -> float array of the state's broadcast shape.
        paper: True for the paper's evidence (the ``paper`` set, every set's first nodes, the
            required columns of a frames table); False for an extension (its own set
            ``paper+<name>``, an optional column, NaN = not observed).
    """

    name: str
    range: tuple[float, float]
    unit: str
    description: str
    state_keys: tuple[str, ...]
    trajectory: Callable[[Series], np.ndarray]
    step: Callable[[State], np.ndarray]
    paper: bool = False

    @property
    def recorded_keys(self) -> tuple[str, ...]:
        """The recorded series ``trajectory`` reads (:func:`recorded_series` of the state keys)."""
        return recorded_series(self.state_keys)

    @property
    def bounded(self) -> bool:
        return not bool(np.isinf(self.range).all())

    @property
    def feature_set(self) -> str:
        """The named set whose last node this feature is (``paper`` for the paper's)."""
        return DEFAULT_FEATURE_SET if self.paper else f"{DEFAULT_FEATURE_SET}+{self.name.lower()}"


def recorded_series(state_keys: tuple[str, ...]) -> tuple[str, ...]:
    """The recorded series that give these state keys, in first-use order: ``<k>_prev`` and
    ``<k>`` from the series ``<k>``, ``tv_v0`` from ``tv_v``."""
    out: list[str] = []
    for key in state_keys:
        base = "tv_v" if key == FIRST_SPEED_KEY else key.removesuffix(_PREV)
        if base not in out:
            out.append(base)
    return tuple(out)


_REGISTRY: dict[str, EvidenceFeature] = {}


def register(feature: EvidenceFeature, replace: bool = False) -> EvidenceFeature:
    """Add ``feature`` to the registry (and so to every list derived from it); returns it.

    Raises:
        ValueError: not an :class:`EvidenceFeature`, a name that is not an identifier, a
            range with low > high, or a name already registered (unless ``replace``), or a
            feature set name another feature already gives.
    """
    if not isinstance(feature, EvidenceFeature):
        raise ValueError(f"register: an EvidenceFeature, got {type(feature).__name__}")
    if not feature.name.isidentifier():
        raise ValueError(f"register: feature name {feature.name!r} is not an identifier")
    lo, hi = feature.range
    if not lo <= hi:
        raise ValueError(f"register: feature {feature.name}: range {feature.range} has low > high")
    old = _REGISTRY.get(feature.name)
    if old is not None and not replace:
        raise ValueError(f"register: feature {feature.name!r} is already registered; pass "
                         f"replace=True to replace it")
    clash = [f.name for f in _REGISTRY.values() if not feature.paper and not f.paper
             and f.name != feature.name and f.feature_set == feature.feature_set]
    if clash:
        raise ValueError(f"register: feature {feature.name!r} would give the feature set "
                         f"{feature.feature_set!r} of {clash[0]!r}")
    _REGISTRY[feature.name] = feature
    return feature


def unregister(name: str) -> None:
    """Remove a registered feature (a test's toy one); ValueError naming it when unknown."""
    get_feature(name)
    del _REGISTRY[name]


def registered_names() -> tuple[str, ...]:
    """Every registered feature's name, in registration order."""
    return tuple(_REGISTRY)


def get_feature(name: str) -> EvidenceFeature:
    """The registered feature ``name``; ValueError naming it and listing the registered ones."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown evidence feature {name!r}; registered: "
                         f"{', '.join(_REGISTRY)}") from None


def get_features(names: tuple[str, ...] | list[str]) -> tuple[EvidenceFeature, ...]:
    return tuple(get_feature(n) for n in names)


def paper_features() -> tuple[str, ...]:
    """The names of the paper's features, in registration order."""
    return tuple(f.name for f in _REGISTRY.values() if f.paper)


def extra_features() -> tuple[str, ...]:
    """The names of the registered features beyond the paper's (optional frames columns)."""
    return tuple(f.name for f in _REGISTRY.values() if not f.paper)


def feature_sets() -> dict[str, tuple[str, ...]]:
    """The named evidence sets: ``paper`` (the paper's features) and, for each extension X,
    ``paper+<x>`` (the paper's features, then X)."""
    paper = paper_features()
    return {DEFAULT_FEATURE_SET: paper,
            **{f.feature_set: (*paper, f.name) for f in _REGISTRY.values() if not f.paper}}


def feature_names(feature_set: str, option: str = "--features") -> tuple[str, ...]:
    """The evidence names of a feature set; ValueError naming ``option`` and the allowed."""
    sets = feature_sets()
    if feature_set not in sets:
        raise ValueError(f"{option} {feature_set!r}: unknown feature set; allowed: "
                         f"{', '.join(sets)}")
    return sets[feature_set]


def feature_set_name(names: tuple[str, ...]) -> str:
    """The name of the feature set with exactly these evidence names (in this order)."""
    sets = feature_sets()
    for name, feats in sets.items():
        if tuple(names) == feats:
            return name
    raise ValueError(f"no feature set has the features {list(names)}; known: "
                     f"{ {k: list(v) for k, v in sets.items()} }")


def feature_sets_help() -> str:
    """The feature sets for a CLI help text, e.g. ``paper (SVO, RA, RV, RD; the default, the
    paper's model) or paper+res (plus RES, the TV's ...)``."""
    paper = paper_features()
    parts = [f"{DEFAULT_FEATURE_SET} ({', '.join(paper)}; the default, the paper's model)"]
    parts += [f"{f.feature_set} (plus {f.name}, {f.description})"
              for f in _REGISTRY.values() if not f.paper]
    return ", ".join(parts[:-1]) + " or " + parts[-1] if len(parts) > 1 else parts[0]


def state_keys_of(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The interaction-state keys the features ``names`` read, in first-use order."""
    out: list[str] = []
    for f in get_features(names):
        out += [k for k in f.state_keys if k not in out]
    return tuple(out)


def recorded_keys_of(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The recorded series the features ``names`` read, in first-use order."""
    return recorded_series(state_keys_of(names))


def trajectory_values(names: tuple[str, ...] | list[str], series: Mapping[str, ArrayLike],
                      where: str = "trajectory") -> dict[str, np.ndarray]:
    """``{name: feature.trajectory(series)}`` for the features ``names`` over one recorded
    interaction (series over frames as float64 arrays of one length).

    Raises:
        ValueError: an unknown feature, a series they need that is missing (naming it and
            the feature) or not 1-D, or series of different lengths.
    """
    feats = get_features(names)
    arrays: dict[str, np.ndarray] = {}
    for f in feats:
        for key in f.recorded_keys:
            if key in arrays:
                continue
            if key not in series:
                raise ValueError(f"{where}: the recording lacks the series {key!r} (needed for "
                                 f"{f.name})")
            a = np.asarray(series[key], dtype=np.float64)
            if a.ndim != 1:
                raise ValueError(f"{where}: {key} must be 1-D, got shape {a.shape}")
            arrays[key] = a
    lengths = {k: a.shape[0] for k, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"{where}: inputs differ in length: {lengths}")
    return {f.name: f.trajectory(arrays) for f in feats}


def step_values(names: tuple[str, ...] | list[str], state: Mapping[str, ArrayLike],
                where: str = "interaction state") -> dict[str, np.ndarray]:
    """``{name: feature.step(state)}`` for the features ``names`` on one step's interaction
    state, each broadcast to the shape of all the state entries they read together.

    Raises:
        ValueError: an unknown feature, a key they need that is missing (naming it and the
            feature), or entries that do not broadcast.
    """
    feats = get_features(names)
    missing = {k: f.name for f in feats for k in f.state_keys if k not in state}
    if missing:
        raise ValueError(f"{where} lacks {list(missing)} (needed for "
                         f"{', '.join(dict.fromkeys(missing.values()))})")
    arrays = {k: np.asarray(state[k], dtype=np.float64) for f in feats for k in f.state_keys}
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError as exc:
        raise ValueError(f"{where}: inputs do not broadcast: {exc}") from exc
    out = {}
    for f in feats:
        v = np.asarray(f.step(arrays), dtype=np.float64)
        out[f.name] = np.broadcast_to(v, shape).copy() if v.shape != shape else v
    return out


class _Derived(Mapping):
    """A read-only mapping computed from the registry at every access (so a feature registered
    later is in it too)."""

    def __init__(self, build: Callable[[], dict]) -> None:
        self._build = build

    def __getitem__(self, key):
        return self._build()[key]

    def __iter__(self) -> Iterator:
        return iter(self._build())

    def __len__(self) -> int:
        return len(self._build())

    def __repr__(self) -> str:
        return repr(self._build())


#: name -> (low, high) of every registered feature: the SVO angle is limited to [0, 90]
#: degrees (eq. 2); the other built-in ones may be any finite number.
EVIDENCE_RANGE: Mapping[str, tuple[float, float]] = _Derived(
    lambda: {f.name: f.range for f in _REGISTRY.values()})
#: name -> unit of every registered feature.
EVIDENCE_UNITS: Mapping[str, str] = _Derived(lambda: {f.name: f.unit for f in _REGISTRY.values()})
#: set name -> feature names (:func:`feature_sets`).
FEATURE_SETS: Mapping[str, tuple[str, ...]] = _Derived(feature_sets)
