"""Statistical parity at a small size: both backends' outcome rates agree (Wilson 95 % overlap).

The full-size run (2000 episodes per policy) is `socialdrive bench parity`, results/parity.md.
"""

from __future__ import annotations

import pytest

from socialdrive.sim.backend_rates import compare_backends

EPISODES = 150


@pytest.mark.parametrize("policy", ["merge", "keep", "random"])
def test_outcome_rates_parity(policy):
    res = compare_backends(policy, EPISODES, seed=10_000)
    assert res["agree"], res["rows"]
