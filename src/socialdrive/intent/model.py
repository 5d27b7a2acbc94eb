"""The fitted intention model: prior P(I) and one discretised Gaussian CPT per evidence node.

The network (paper Fig. 5, eq. 4) is the naive-Bayes structure ``I -> SVO, RA, RV, RD``:
the joint is ``P(I) * prod_Y P(Y | I)`` (eq. 11).  The paper's top layer (PA, PT: positions,
speeds and accelerations of AV and TV) enters only through the deterministic functions of
:mod:`socialdrive.features.interaction`, so it carries no probability table and is not a node
here; see docs/intention-model.md.

:class:`IntentModel` is the in-memory form shared by the pyAgrum network
(:mod:`socialdrive.intent.bayesnet`), the vectorised posterior
(:mod:`socialdrive.intent.posterior`) and the model file (:mod:`socialdrive.intent.model_io`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, feature_names, feature_set_name
from socialdrive.features.interaction import FEATURES
from socialdrive.intent.discretise import (
    Gaussian,
    bin_masses,
    check_k,
    check_percentiles,
    equal_width_edges,
    fit_gaussian,
    support_bounds,
)
from socialdrive.intent.labels import CLASSES, parse_labels

DEFAULT_K = 10
#: Lower / upper percentile of the support (eq. 7).  1 % / 99 %: the support keeps 98 % of
#: each class's mass inside, and the widest class does not stretch the bins into sparse tails.
DEFAULT_P1 = 0.01
DEFAULT_P2 = 0.99


@dataclass(frozen=True)
class VariableModel:
    """One evidence node: bin edges (k+1), Gaussians per class, CPT rows (2, k) per CLASSES."""

    name: str
    edges: np.ndarray
    gaussian: dict[str, Gaussian]
    cpt: np.ndarray

    @property
    def k(self) -> int:
        """Number of bins."""
        return int(self.cpt.shape[1])


@dataclass(frozen=True)
class IntentModel:
    """Prior P(I) (index order CLASSES) and the four discretised evidence nodes."""

    prior: np.ndarray
    k: int
    p1: float
    p2: float
    variables: dict[str, VariableModel]
    #: The evidence nodes, in order: a feature set of socialdrive.features.feature_sets
    #: (the paper's SVO, RA, RV, RD unless the model was fitted with another set).
    features: tuple[str, ...] = FEATURES
    #: log P(Y in bin | yielding) - log P(Y in bin | passing), shape (len(features), k).
    log_ratio: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        feature_set_name(self.features)  # a known set, or ValueError
        table = np.stack([np.log(self.variables[n].cpt[1]) - np.log(self.variables[n].cpt[0])
                          for n in self.features])
        object.__setattr__(self, "log_ratio", table)

    @property
    def feature_set(self) -> str:
        """The name of the model's feature set ("paper", "paper+res")."""
        return feature_set_name(self.features)

    @property
    def prior_log_odds(self) -> float:
        """log P(yielding) - log P(passing)."""
        return float(np.log(self.prior[1]) - np.log(self.prior[0]))


def discretise_variable(name: str, gaussians: Mapping[str, Gaussian], k: int,
                        p1: float, p2: float) -> VariableModel:
    """Edges and CPT of one node from its per-class Gaussians (eq. 7-10)."""
    gs = [gaussians[c] for c in CLASSES]
    lo, hi = support_bounds(gs, p1, p2)
    edges = equal_width_edges(lo, hi, k)
    cpt = np.stack([bin_masses(g, edges) for g in gs])
    return VariableModel(name, edges, {c: gaussians[c] for c in CLASSES}, cpt)


def fit_model(features: Mapping[str, ArrayLike], labels: ArrayLike, k: int = DEFAULT_K,
              p1: float = DEFAULT_P1, p2: float = DEFAULT_P2,
              feature_set: str = DEFAULT_FEATURE_SET) -> IntentModel:
    """Fit the network from per-frame evidence and labels.

    Args:
        features: ``{"SVO", "RA", "RV", "RD"}`` -> 1-D arrays of equal length (a DataFrame
            with these columns works too).  Non-finite values are ignored per variable.
        labels: per frame, 1/"yielding" or 0/"passing".
        k: bins per evidence variable.
        p1, p2: support percentiles (eq. 7).
        feature_set: the evidence nodes (socialdrive.features.feature_sets): "paper" (the
            default) or "paper+res" (then ``features`` needs a RES column too).

    Returns:
        The model; P(I) from the class counts of the frames.

    Raises:
        ValueError: a missing feature, lengths that differ, bad labels, a class with fewer
            than 2 frames, bad k (an integer in 1..MAX_K) / p1 / p2.
    """
    k = check_k(k)
    check_percentiles(p1, p2)
    names = feature_names(feature_set, "feature_set")
    y = parse_labels(labels)
    n = y.shape[0]
    cols: dict[str, np.ndarray] = {}
    for name in names:
        if name not in features:
            raise ValueError(f"fit_model: missing feature {name!r}")
        col = np.asarray(features[name], dtype=np.float64)
        if col.shape != (n,):
            raise ValueError(f"fit_model: feature {name!r} has shape {col.shape}, "
                             f"labels have length {n}")
        cols[name] = col
    counts = np.array([(y == 0).sum(), (y == 1).sum()], dtype=np.float64)
    for c, cnt in zip(CLASSES, counts, strict=True):
        if cnt < 2:
            raise ValueError(f"fit_model: class {c!r} has {int(cnt)} frame(s), need >= 2")
    variables = {}
    for name in names:
        gaussians = {c: fit_gaussian(cols[name][y == i], f"{name} | {c}")
                     for i, c in enumerate(CLASSES)}
        variables[name] = discretise_variable(name, gaussians, k, p1, p2)
    return IntentModel(counts / counts.sum(), int(k), float(p1), float(p2), variables, names)
