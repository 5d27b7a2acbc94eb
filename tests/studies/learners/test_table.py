import csv

from socialdrive.runs.evaluate import METRICS
from socialdrive.studies.learners.table import (
    PAPER_TABLE_II,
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
