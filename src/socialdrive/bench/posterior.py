"""Throughput of the posterior: pyAgrum LazyPropagation (per row) against batched numpy."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from socialdrive.features.interaction import EVIDENCE_RANGE, FEATURES
from socialdrive.intent.bayesnet import PyAgrumPosterior
from socialdrive.intent.model import IntentModel, fit_model
from socialdrive.intent.posterior import posterior_yield
from socialdrive.intent.synthetic import synthetic_frames


@dataclass(frozen=True)
class BenchResult:
    """Posteriors per second of both implementations, measured in one run."""

    pyagrum_rows: int
    pyagrum_per_s: float
    numpy_rows: int
    numpy_per_s: float
    max_abs_diff: float

    @property
    def speedup(self) -> float:
        """numpy throughput / pyAgrum throughput."""
        return self.numpy_per_s / self.pyagrum_per_s


def random_evidence(model: IntentModel, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Evidence spread 20 % beyond each variable's support (so edge bins are exercised),
    within the physical range of each variable (SVO in [0, 90] degrees)."""
    rng = np.random.default_rng(seed)
    out = {}
    for name in FEATURES:
        e = model.variables[name].edges
        pad = 0.2 * (e[-1] - e[0])
        lo, hi = EVIDENCE_RANGE[name]
        out[name] = np.clip(rng.uniform(e[0] - pad, e[-1] + pad, n), lo, hi)
    return out


def run_bench(model: IntentModel | None = None, pyagrum_rows: int = 2000,
              numpy_rows: int = 1_000_000, repeats: int = 3, seed: int = 0) -> BenchResult:
    """Time both posteriors on random evidence (numpy: best of ``repeats`` batched runs).

    The default model is fitted to a synthetic frames table
    (:func:`socialdrive.intent.synthetic.synthetic_frames`); throughput does not depend on
    the CPT values, only on k.
    """
    if model is None:
        df = synthetic_frames(n_cases=36, seed=seed)
        model = fit_model(df, df["label"])
    ev_small = random_evidence(model, pyagrum_rows, seed)
    engine = PyAgrumPosterior(model)
    t0 = time.perf_counter()
    p_agrum = engine.posterior_yield(ev_small)
    t_agrum = time.perf_counter() - t0
    diff = float(np.abs(p_agrum - posterior_yield(model, ev_small)).max())

    ev_big = random_evidence(model, numpy_rows, seed + 1)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        posterior_yield(model, ev_big)
        best = min(best, time.perf_counter() - t0)
    return BenchResult(pyagrum_rows, pyagrum_rows / t_agrum, numpy_rows, numpy_rows / best, diff)
