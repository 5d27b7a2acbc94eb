import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.features.frames import FRAME_COLUMNS_WITH_LC as FRAME_COLUMNS
from socialdrive.intent.frames_table import read_frames
from socialdrive.sim.batch.interactions import record_batch_interactions
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.constants import AV, TV
from socialdrive.sim.interactions import CASE_COLUMNS, HALF_WINDOW, SERIES_COLUMNS
from socialdrive.studies.intention.plot_cases import SERIES_REQUIRED, read_series
from tests.cli.refusal import refused
from tests.sim.helpers import check_kinematics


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


def _replay_batch(seed: int, tv: int, config=None) -> pd.DataFrame:
    """The reference for the series: episode `seed` played again on a one-env BatchVectorEnv
    (the stream `seed`, the merge policy), the AV's and TV `tv`'s x and v read off the live
    state after every policy step (frame = `state.steps`), until the episode ends."""
    env = BatchVectorEnv(1, config)
    env.reset(seed=seed)
    sim, act = env.sim, make_batch_policy("merge")
    rows, done = [], False
    while not done:
        s = sim.state
        rows.append({"frame": int(s.steps[0]), "ego_x": s.x[0, AV], "ego_v": s.v[0, AV],
                     "tv_x": s.x[0, TV + tv], "tv_v": s.v[0, TV + tv]})
        _, _, term, trunc, _ = env.step(act(sim))
        done = bool(term[0] or trunc[0])
    return pd.DataFrame(rows)


def _check_series(result, config=None, n_cases=4) -> None:
    s, f = result.series, result.frames
    assert list(s.columns) == list(SERIES_COLUMNS)
    assert set(SERIES_REQUIRED) <= set(s.columns)  # what `intent plot --series` reads
    np.testing.assert_array_equal(s[["case_id", "frame"]].to_numpy(),
                                  f[["case_id", "frame"]].to_numpy())
    for case in result.cases.head(n_cases).itertuples():
        tv = int(getattr(case, "case_tv", 0))
        ref = _replay_batch(int(case.seed), tv, config)
        got = s[s["case_id"] == case.case_id].merge(ref, on="frame", suffixes=("", "_ref"))
        assert len(got) >= 6  # a policy step is 5 frames: >= 6 of a 31..61-frame window
        for col in ("ego_x", "ego_v", "tv_x", "tv_v"):
            np.testing.assert_allclose(got[col], got[f"{col}_ref"], rtol=0, atol=1e-9,
                                       err_msg=f"case {case.case_id} {col}")


def test_series_is_the_replayed_av_and_tv(recorded):
    _check_series(recorded)


def test_series_of_a_stream_is_the_case_tv():
    config = {"preset": "dense"}
    result = record_batch_interactions(8, "merge", seed=0, config=config)
    assert set(result.cases["case_tv"]) >= {0, 1}  # the case's TV is not always TV 0
    _check_series(result, config, n_cases=8)


def test_series_is_kinematically_consistent(recorded):
    """The simulators move a vehicle by v cos(heading) dt per frame, v the speed before the
    frame: x[t+1] - x[t] = v[t] dt exactly for the TV (it keeps its lane) and within 3 % below
    it for the AV (its heading during the lane change); y is a lane centre (4 i) at frame 0."""
    check_kinematics(recorded.series, dt=0.1)


def test_cli_record_writes_the_series(tmp_path):
    out, cases, series = tmp_path / "f.csv", tmp_path / "c.csv", tmp_path / "s.csv"
    r = CliRunner().invoke(app, ["intent", "record", "--episodes", "6", "--backend", "batch",
                                 "--out", str(out), "--cases", str(cases),
                                 "--series", str(series)])
    assert r.exit_code == 0, r.output
    s, f = read_series(series), read_frames(out)
    assert list(pd.read_csv(series).columns) == list(SERIES_COLUMNS)
    np.testing.assert_array_equal(s[["case_id", "frame"]].to_numpy(),
                                  f.sort_values(["case_id", "frame"])[["case_id", "frame"]])
    run = ["intent", "record", "--episodes", "2", "--backend", "batch"]
    refused([*run, "--out", str(out), "--series", str(out)], "--series", "are the same file",
            absent="episodes:")
    refused([*run, "--out", str(tmp_path / "g.csv"), "--series", str(tmp_path)],
            "--series", "is a folder", absent="episodes:")
    refused([*run, "--out", str(tmp_path / "g.csv"), "--series", str(out / "s.csv")],
            "--series", "is a file, not a folder", absent="episodes:")
