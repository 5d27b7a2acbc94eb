"""The batch backend's bookkeeping: the perception ring buffer growing mid-run, scenario checks."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.sim.batch.scenario import sample_scenarios
from socialdrive.sim.batch.simulator import BatchSimulator


def _scen(sim, n, seed, reaction):
    sc = sample_scenarios(BatchSimulator(1).config, np.random.default_rng(seed), n)  # same draws
    sc["tv_reaction_time"] = np.full(n, reaction)
    return sc


def test_percept_buffer_grows_without_losing_percepts():
    """A longer delay injected into one env mid-run leaves the others' trajectories unchanged."""
    small = BatchSimulator(2, {"tv_reaction_time": 0.3})  # buffer of 4 percepts
    large = BatchSimulator(2, {"tv_reaction_time": [0.3, 1.5]})  # 16
    assert small.state.percepts.shape[1] < large.state.percepts.shape[1]
    for sim in (small, large):
        sim.reset(np.arange(2), _scen(sim, 2, 0, 0.6))
        for _ in range(3):
            sim.step(np.array([1, 0]))
        sim.reset(np.array([1]), _scen(sim, 1, 1, 1.4))  # needs 15 percepts
        for _ in range(4):
            sim.step(np.array([0, 1]))
    assert small.state.percepts.shape[1] >= 15
    for key in ("x", "y", "v", "h", "need"):
        np.testing.assert_array_equal(getattr(small.state, key), getattr(large.state, key))


def test_bad_scenarios_name_the_key():
    sim = BatchSimulator(2)
    sc = sample_scenarios(sim.config, np.random.default_rng(0), 2)
    with pytest.raises(ValueError, match="fv_gap"):
        sim.reset(np.arange(2), {**sc, "fv_gap": np.zeros(3)})
    with pytest.raises(ValueError, match="tv_intention"):
        sim.reset(np.arange(2), {**sc, "tv_intention": np.array(["kind", "passing"], dtype=object)})
    with pytest.raises(ValueError, match="bogus"):
        sim.reset(np.arange(2), {**sc, "bogus": np.zeros(2)})
    with pytest.raises(ValueError, match="actions"):
        sim.reset(np.arange(2), sc)
        sim.step(np.array([0, 7]))
