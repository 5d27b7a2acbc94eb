import csv

import pytest

from socialdrive.runs.evaluate import METRICS
from socialdrive.studies.learners.table import (
    PAPER_TABLE_II,
    pooled_check,
    render_markdown,
    table_rows,
    write_csv,
)


def _summary(v):
    out = {"episodes": 10}
    for m in METRICS:
        out[m], out[m + "_lo"], out[m + "_hi"] = v, v - 0.01, v + 0.01
    return out


def test_rows_per_seed_and_pooled_and_the_csv_contract(tmp_path):
    rows = table_rows({"DQN": {0: _summary(0.1), 1: _summary(0.3)}, "DQN-YI": {0: _summary(0.2)}})
    assert [(r["method"], r["seed"]) for r in rows] == [
        ("DQN", 0), ("DQN", 1), ("DQN", "all"), ("DQN-YI", 0), ("DQN-YI", "all")]
    path = write_csv(tmp_path / "table2.csv", rows)
    with path.open() as f:
        got = list(csv.DictReader(f))
    assert list(got[0])[:8] == ["method", "seed", "episodes", "collision_rate", "collision_rate_lo",
                                "collision_rate_hi", "success_rate", "success_rate_lo"]
    for col in ("neither_rate", "avg_reward", "avg_speed", "avg_speed_hi"):
        assert col in got[0]
    assert got[2]["seed"] == "all" and float(got[2]["collision_rate"]) == 0.2
    md = render_markdown(rows, "# T")
    assert "| DQN | 2 | 20 |" in md and f"{PAPER_TABLE_II['DQN'][0]:.2f}" in md


def test_the_highway_env_check_taken_together_a_value_worked_by_hand():
    """Success 0.80 of 1000 vs 0.78 of 5000 and 0.95 of 2000 vs 0.96 of 5000: mean +0.50
    points, half-width 1.96 sqrt(1.9432e-4 + 3.143e-5) / 2 = 1.47 points. Collision 0.18/0.20
    and 0.05/0.04: mean -0.50, half-width 1.96 sqrt(1.796e-4 + 3.143e-5) / 2 = 1.42."""
    def check(s, c, n, s_b, c_b):
        return {"method": "DQN", "seed": 0, "n": n, "n_other": 5000,
                "highway": {"success_rate": s, "collision_rate": c},
                "other": {"success_rate": s_b, "collision_rate": c_b}}

    checks = [check(0.80, 0.18, 1000, 0.78, 0.20), check(0.95, 0.05, 2000, 0.96, 0.04)]
    pooled = pooled_check(checks)
    assert pooled["success_rate"] == pytest.approx((0.005, 0.005 - 0.014724, 0.005 + 0.014724,
                                                    1), abs=2e-6)
    assert pooled["collision_rate"] == pytest.approx(
        (-0.005, -0.005 - 0.014236, -0.005 + 0.014236, 1), abs=2e-6)
    assert pooled_check(checks[:1]) is None  # one evaluation: its own note says it
    assert pooled_check([checks[0], dict(checks[1], n=None)]) is None
