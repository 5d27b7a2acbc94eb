import csv

from socialdrive.runs.evaluate import METRICS
from socialdrive.studies.learners.table import (
    PAPER_TABLE_II,
    highway_pooled_note,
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


def test_the_highway_env_checks_pooled_note_a_value_worked_by_hand():
    """Success 0.80 of 1000 vs 0.78 of 5000 and 0.95 of 2000 vs 0.96 of 5000: mean +0.50
    points, half-width 1.96 sqrt(1.9432e-4 + 3.143e-5) / 2 = 1.47 points. Collision 0.18/0.20
    and 0.05/0.04: mean -0.50, half-width 1.96 sqrt(1.796e-4 + 3.143e-5) / 2 = 1.42."""
    def check(s, c, n, s_b, c_b):
        return {"method": "DQN", "seed": 0, "n": n, "n_other": 5000,
                "highway": {"success_rate": s, "collision_rate": c},
                "other": {"success_rate": s_b, "collision_rate": c_b}}

    checks = [check(0.80, 0.18, 1000, 0.78, 0.20), check(0.95, 0.05, 2000, 0.96, 0.04)]
    note = highway_pooled_note(checks, "batch")
    assert "its 2 evaluations together (exploratory" in note
    assert ("success +0.50 points (95 % interval -0.97 to +1.97; higher on highway-env in 1 of "
            "2); collision -0.50 points (95 % interval -1.92 to +0.92; higher on highway-env in "
            "1 of 2)") in note
    assert highway_pooled_note(checks[:1], "batch") is None  # one evaluation: its own note
    assert highway_pooled_note([checks[0], dict(checks[1], n=None)], "batch") is None
