"""Hypothesis strategies and small builders shared by the intent tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from socialdrive.features.interaction import FEATURES
from socialdrive.intent.discretise import Gaussian
from socialdrive.intent.labels import CLASSES
from socialdrive.intent.model import IntentModel, discretise_variable

gaussians = st.builds(
    Gaussian,
    mu=st.floats(min_value=-100.0, max_value=100.0),
    sigma=st.floats(min_value=0.05, max_value=30.0),
)


@st.composite
def models(draw: st.DrawFn, max_k: int = 20) -> IntentModel:
    """A random valid model: random Gaussians per class and variable, random k and prior."""
    k = draw(st.integers(min_value=1, max_value=max_k))
    p1 = draw(st.floats(min_value=1e-4, max_value=0.2))
    p2 = draw(st.floats(min_value=0.8, max_value=1 - 1e-4))
    py = draw(st.floats(min_value=0.01, max_value=0.99))
    variables = {
        name: discretise_variable(name, {c: draw(gaussians) for c in CLASSES}, k, p1, p2)
        for name in FEATURES
    }
    return IntentModel(np.array([1 - py, py]), k, p1, p2, variables)


def evidence_for(model: IntentModel, n: int, seed: int, nan_frac: float = 0.1) -> np.ndarray:
    """(n, 4) evidence spread well beyond each support, with some NaN (missing); SVO
    clipped to its physical range [0, 90] (the posterior refuses angles outside it)."""
    rng = np.random.default_rng(seed)
    cols = []
    for name in FEATURES:
        e = model.variables[name].edges
        pad = 0.5 * (e[-1] - e[0]) + 1.0
        col = rng.uniform(e[0] - pad, e[-1] + pad, n)
        if name == "SVO":
            col = np.clip(col, 0.0, 90.0)
        col[rng.random(n) < nan_frac] = np.nan
        cols.append(col)
    return np.column_stack(cols)
