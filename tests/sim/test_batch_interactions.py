import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.features.frames import FRAME_COLUMNS_WITH_LC as FRAME_COLUMNS
from socialdrive.intent.frames_table import read_frames
from socialdrive.sim.batch.interactions import record_batch_interactions
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.interactions import CASE_COLUMNS, HALF_WINDOW


@pytest.fixture(scope="module")
def recorded():
    return record_batch_interactions(40, "merge", seed=7)


def test_same_tables_as_the_highway_recorder(recorded):
    assert list(recorded.frames.columns) == list(FRAME_COLUMNS)
    assert list(recorded.cases.columns) == list(CASE_COLUMNS)
    c = recorded.cases
    assert len(c) + len(recorded.dropped_seeds) == 40 and len(c) > 30
    assert (c["n_frames"] <= 2 * HALF_WINDOW + 1).all()
    assert ((c["start_frame"] <= c["lc_frame"]) & (c["lc_frame"] <= c["end_frame"])).all()
    assert (c["start_frame"] == np.maximum(0, c["lc_frame"] - HALF_WINDOW)).all()


def test_deterministic_and_labels_are_the_streams_intentions(recorded):
    again = record_batch_interactions(40, "merge", seed=7)
    pd.testing.assert_frame_equal(recorded.frames, again.frames)
    for case in recorded.cases.head(8).itertuples():
        _, info = BatchVectorEnv(1).reset(seed=int(case.seed))  # env 0 draws from seed + 0
        assert case.label == info["tv_intention"][0]


def test_cli_record_on_the_batch_backend(tmp_path):
    out, cases = tmp_path / "f.csv", tmp_path / "c.csv"
    r = CliRunner().invoke(app, ["intent", "record", "--episodes", "12", "--backend", "batch",
                                 "--out", str(out), "--cases", str(cases)])
    assert r.exit_code == 0, r.output
    assert read_frames(out)["case_id"].nunique() == len(pd.read_csv(cases))
    bad = CliRunner().invoke(app, ["intent", "record", "--episodes", "2", "--backend", "carla",
                                   "--out", str(out)])
    assert bad.exit_code == 2 and "carla" in bad.output
