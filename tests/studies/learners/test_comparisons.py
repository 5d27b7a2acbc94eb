import numpy as np
import pytest
from scipy.stats import ttest_ind

from socialdrive.studies.learners.comparisons import (
    render_by_intention,
    render_differences,
    welch_difference,
)


def test_welch_interval_agrees_with_scipys_welch_test():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a, b = rng.normal(0.1, 0.03, 5), rng.normal(0.08, 0.05, 5)
        d, lo, hi = welch_difference(a, b)
        assert np.isclose(d, a.mean() - b.mean())
        p = ttest_ind(a, b, equal_var=False).pvalue
        assert (lo > 0 or hi < 0) == (p < 0.05)


def test_welch_needs_two_values_and_handles_zero_spread():
    with pytest.raises(ValueError, match=">= 2"):
        welch_difference([1.0], [1.0, 2.0])
    assert welch_difference([1.0, 1.0], [0.5, 0.5]) == (0.5, 0.5, 0.5)


def _runs(values):
    return {k: {"collision_rate": v, "success_rate": 1 - v, "avg_reward": 10 * (1 - v)}
            for k, v in enumerate(values)}


def test_differences_star_only_what_exceeds_the_seed_spread():
    per_run = {"DQN": _runs([0.10, 0.12, 0.11, 0.09, 0.10]),
               "Same": _runs([0.11, 0.09, 0.12, 0.10, 0.10]),
               "Better": _runs([0.02, 0.03, 0.02, 0.01, 0.02])}
    lines = render_differences(per_run)
    same = next(line for line in lines if line.startswith("| Same"))
    better = next(line for line in lines if line.startswith("| Better"))
    assert "*" not in same
    assert better.count("*") == 3 and "-8.40" in better
    assert render_differences({"DQN": _runs([0.1])}) == []


def test_by_intention_table_reports_both_outcomes():
    g = {"episodes": 100, "collision_rate": 0.1, "success_rate": 0.9}
    p = {"episodes": 50, "collision_rate": 0.3, "success_rate": 0.6}
    lines = render_by_intention({"DQN": {0: {"yielding": g, "passing": p},
                                         1: {"yielding": g, "passing": p}}})
    row = lines[-1]
    assert row.startswith("| DQN | 100 | 10.00 [10.00, 10.00] | 90.00")
    assert "| 50 | 30.00 [30.00, 30.00] | 60.00" in row
