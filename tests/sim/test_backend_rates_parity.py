"""Statistical parity at a small size: both backends' outcome rates agree (Wilson 95 % overlap).

The full-size run (2000 episodes per policy) is `socialdrive bench parity`, results/parity.md.
Few highway-env episodes (the costly side) and many batch ones (a few hundredths of the cost
each): the intervals then overlap only for a smaller difference than with 150 of each, at half the
cost (docs/batch-backend.md, "Parity results"; with the batch TVs' yield share cut to 0.6 of
p_yield, 75/3000 fails on `merge`, 150/150 did not).
"""

from __future__ import annotations

import pytest

from socialdrive.sim.backend_rates import compare_backends

EPISODES = 75  # highway-env
BATCH_EPISODES = 3000


@pytest.mark.parametrize("policy", ["merge", "keep", "random"])
def test_outcome_rates_parity(policy):
    res = compare_backends(policy, EPISODES, seed=10_000, batch_episodes=BATCH_EPISODES)
    assert res["batch_episodes"] == BATCH_EPISODES
    assert res["agree"], res["rows"]
