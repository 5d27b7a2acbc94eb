"""The intention model as a pyAgrum BayesNet and its exact posterior by LazyPropagation.

Structure (paper Fig. 5, eq. 4): ``I -> SVO, I -> RA, I -> RV, I -> RD``.  ``I`` is a
LabelizedVariable with the states of :data:`socialdrive.intent.labels.CLASSES`; each evidence
node is a LabelizedVariable with k states ``b0 .. b{k-1}`` (the bins, low to high) whose
description records the bin edges, so the .bifxml file is self-describing.

This is the reference implementation of eq. (11)-(14); the vectorised
:mod:`socialdrive.intent.posterior` must agree with it.
"""

from __future__ import annotations

import json

import numpy as np
import pyagrum as gum

from socialdrive.intent.labels import CLASSES
from socialdrive.intent.model import IntentModel
from socialdrive.intent.posterior import Evidence, bin_indices

INTENTION = "I"


def bin_labels(k: int) -> list[str]:
    """State names of a k-bin evidence node."""
    return [f"b{i}" for i in range(k)]


def to_bayesnet(model: IntentModel) -> gum.BayesNet:
    """Build the pyAgrum network with the model's prior and CPTs."""
    bn = gum.BayesNet("yielding_intention")
    i_id = bn.add(gum.LabelizedVariable(INTENTION, "intention of the TV", list(CLASSES)))
    bn.cpt(INTENTION).fillWith(model.prior.tolist())
    for name in model.features:
        var = model.variables[name]
        desc = "bin edges " + json.dumps(var.edges.tolist())
        v_id = bn.add(gum.LabelizedVariable(name, desc, bin_labels(var.k)))
        bn.addArc(i_id, v_id)
        for c_idx, c in enumerate(CLASSES):
            bn.cpt(name)[{INTENTION: c}] = var.cpt[c_idx].tolist()
    return bn


class PyAgrumPosterior:
    """P(I = yielding | E) by pyAgrum LazyPropagation, one evidence row at a time."""

    def __init__(self, model: IntentModel) -> None:
        self.model = model
        self.bn = to_bayesnet(model)
        self.engine = gum.LazyPropagation(self.bn)
        self._yield_idx = CLASSES.index("yielding")

    def posterior_row(self, bins: np.ndarray) -> float:
        """Posterior for one row of bin indices (model.features order; -1 = no evidence)."""
        ev = {name: int(b) for name, b in zip(self.model.features, bins, strict=True) if b >= 0}
        self.engine.setEvidence(ev)
        self.engine.makeInference()
        return float(self.engine.posterior(INTENTION).toarray()[self._yield_idx])

    def posterior_yield(self, evidence: Evidence) -> np.ndarray:
        """P(yielding | E) for every row of evidence (same input forms as the numpy one)."""
        bins = bin_indices(self.model, evidence)
        flat = bins.reshape(-1, len(self.model.features))
        out = np.array([self.posterior_row(row) for row in flat], dtype=np.float64)
        return out.reshape(bins.shape[:-1])
