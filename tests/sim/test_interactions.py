"""`socialdrive.sim.interactions` and `socialdrive intent record`: labelled sim interactions."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import socialdrive  # noqa: F401  (registers the environment)
from socialdrive.cli import app
from socialdrive.features.frames import FRAME_COLUMNS as NGSIM_FRAME_COLUMNS
from socialdrive.features.frames import FRAME_COLUMNS_WITH_LC as FRAME_COLUMNS
from socialdrive.intent.frames_table import lane_change_frames, read_frames
from socialdrive.intent.model import fit_model
from socialdrive.intent.model_io import model_to_dict
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.highway.interactions import record_interactions
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.interactions import (
    CASE_COLUMNS,
    SERIES_COLUMNS,
    case_from_log,
    interaction_window,
    lane_change_frame,
)
from socialdrive.studies.intention.plot_cases import SERIES_REQUIRED
from tests.sim.helpers import check_kinematics

runner = CliRunner()
N_EPISODES = 6


@pytest.fixture(scope="module")
def recorded():
    return record_interactions(N_EPISODES, "merge", seed=3)


def test_columns_are_the_ngsim_frames_columns_plus_lc_frame(recorded) -> None:
    assert list(recorded.frames.columns) == [*NGSIM_FRAME_COLUMNS, "lc_frame"]
    assert list(recorded.cases.columns) == list(CASE_COLUMNS)
    c = recorded.cases
    assert (c["label_matches_outcome"] == (c["label"] == c["outcome_label"])).all()


def test_same_seed_same_tables(recorded) -> None:
    again = record_interactions(N_EPISODES, "merge", seed=3)
    pd.testing.assert_frame_equal(recorded.frames, again.frames)
    pd.testing.assert_frame_equal(recorded.cases, again.cases)
    other = record_interactions(2, "merge", seed=50)
    assert not np.array_equal(other.frames["RD"].to_numpy()[:20],
                              recorded.frames["RD"].to_numpy()[:20])


def test_labels_are_the_env_ground_truth(recorded) -> None:
    env = gym.make(ENV_ID)
    for case in recorded.cases.itertuples():
        _, info = env.reset(seed=int(case.seed))
        assert case.label == info["tv_intention"] == env.unwrapped.scenario["tv_intention"]
        rows = recorded.frames[recorded.frames["case_id"] == case.case_id]
        assert (rows["label"] == case.label).all()
    assert list(recorded.cases["seed"]) == list(range(3, 3 + N_EPISODES))


def test_window_is_the_lane_change_point_plus_minus_30_clipped(recorded) -> None:
    for case in recorded.cases.itertuples():
        rows = recorded.frames[recorded.frames["case_id"] == case.case_id]
        assert rows["frame"].tolist() == list(range(case.start_frame, case.end_frame + 1))
        assert case.start_frame == max(0, case.lc_frame - 30)
        assert case.end_frame == min(case.episode_frames - 1, case.lc_frame + 30)
    # the reader finds the lane-change point of a clipped window from the lc_frame column
    lc = lane_change_frames(recorded.frames)
    assert lc.to_dict() == recorded.cases.set_index("case_id")["lc_frame"].astype(float).to_dict()


def _replay_highway(seed: int) -> pd.DataFrame:
    """The reference for the series: episode `seed` played again on highway-env (the merge
    policy), the AV's and the TV's x and speed read off the live vehicles after each policy
    step (frame = 5 k: 10 Hz simulation, 2 Hz policy), until the episode ends."""
    env = gym.make(ENV_ID)
    env.reset(seed=seed)
    base, act = env.unwrapped, make_policy("merge", seed=seed)
    per_step = base.config["simulation_frequency"] // base.config["policy_frequency"]
    rows, done, k = [], False, 0
    while not done:
        av, tv = base.vehicle, base.tv
        rows.append({"frame": k * per_step, "ego_x": av.position[0], "ego_v": av.speed,
                     "tv_x": tv.position[0], "tv_v": tv.speed})
        _, _, term, trunc, _ = env.step(act(base))
        done, k = term or trunc, k + 1
    env.close()
    return pd.DataFrame(rows)


def test_series_is_the_replayed_av_and_tv(recorded) -> None:
    s, f = recorded.series, recorded.frames
    assert list(s.columns) == list(SERIES_COLUMNS) and set(SERIES_REQUIRED) <= set(s.columns)
    np.testing.assert_array_equal(s[["case_id", "frame"]].to_numpy(),
                                  f[["case_id", "frame"]].to_numpy())
    for case in recorded.cases.head(3).itertuples():
        ref = _replay_highway(int(case.seed))
        got = s[s["case_id"] == case.case_id].merge(ref, on="frame", suffixes=("", "_ref"))
        assert len(got) >= 6
        for col in ("ego_x", "ego_v", "tv_x", "tv_v"):
            np.testing.assert_allclose(got[col], got[f"{col}_ref"], rtol=0, atol=1e-9,
                                       err_msg=f"case {case.case_id} {col}")


def test_series_is_kinematically_consistent(recorded) -> None:
    check_kinematics(recorded.series, dt=0.1)


def test_window_helpers() -> None:
    assert lane_change_frame(np.array([2, 2, 2, 1, 2, 1])) == 3
    assert lane_change_frame(np.array([2, 2, 2])) is None
    assert interaction_window(100, 10) == (0, 40)
    assert interaction_window(100, 80) == (50, 99)
    assert interaction_window(100, 50) == (20, 80)
    with pytest.raises(ValueError, match="outside"):
        interaction_window(10, 10)


def _log(n: int, lc: int | None) -> pd.DataFrame:
    t = np.arange(n) * 0.1
    lane = np.full(n, 2)
    if lc is not None:
        lane[lc:] = 1
    return pd.DataFrame({"av_x": 30 * t, "av_speed": 30.0, "av_acc": 0.0, "av_lane": lane,
                         "tv_x": 40 * t - 10, "tv_speed": 40.0, "tv_acc": 0.0})


def test_case_from_log_features_and_outcome_label() -> None:
    rows, facts = case_from_log(_log(50, 12), case_id=7, label="yielding")
    assert (facts["start_frame"], facts["end_frame"], facts["n_frames"]) == (0, 42, 43)
    assert np.allclose(rows["RV"], -10.0) and np.allclose(rows["RA"], 0.0)
    assert np.allclose(rows["RD"], 30 * 0.1 * rows["frame"] - 40 * 0.1 * rows["frame"] + 10)
    assert np.allclose(rows["SVO"], np.degrees(np.arctan2(3.0, 4.0)))
    # the TV (faster) is ahead at frame 42: the NGSIM outcome rule says passing
    assert facts["outcome_label"] == "passing" and facts["tv_behind_at_start"]
    assert case_from_log(_log(50, None), 0, "passing") is None
    with pytest.raises(ValueError, match="tv_speed"):
        case_from_log(_log(50, 12).drop(columns="tv_speed"), 0, "passing")


def test_keep_policy_drops_every_episode() -> None:
    r = record_interactions(2, "keep", seed=0)
    assert r.dropped_seeds == [0, 1] and len(r.cases) == 0 and len(r.frames) == 0
    assert "dropped (no lane change): 2" in r.summary()


def test_env_factory_is_a_parameter() -> None:
    made = []

    def factory(config):
        made.append(config)
        return gym.make(ENV_ID, config=config)

    r = record_interactions(1, "merge", seed=0, config={"preset": "paper-case-2"},
                            env_factory=factory)
    assert made == [{"preset": "paper-case-2"}]
    assert r.cases["label"].tolist() == ["passing"]


@pytest.mark.parametrize("episodes", [0, -3])
def test_bad_episode_count(episodes: int) -> None:
    with pytest.raises(ValueError, match=r"episodes=-?[0-9]+: must be an integer >= 1"):
        record_interactions(episodes)


def test_cli_record_then_fit(tmp_path) -> None:
    frames, cases = tmp_path / "f.csv", tmp_path / "sub" / "c.csv"
    res = runner.invoke(app, ["intent", "record", "--episodes", "3", "--seed", "3",
                              "--out", str(frames), "--cases", str(cases), "--no-progress",
                              "--series", str(tmp_path / "s.csv")])
    assert res.exit_code == 0, res.output
    assert "dropped (no lane change): 0" in res.output
    series = pd.read_csv(tmp_path / "s.csv")
    assert list(series.columns) == list(SERIES_COLUMNS)
    np.testing.assert_array_equal(series[["case_id", "frame"]].to_numpy(),
                                  pd.read_csv(frames)[["case_id", "frame"]].to_numpy())
    df = read_frames(frames)
    assert df["case_id"].nunique() == 3 and list(pd.read_csv(frames).columns) == list(FRAME_COLUMNS)
    assert pd.read_csv(cases)["seed"].tolist() == [3, 4, 5]
    fit = runner.invoke(app, ["intent", "fit", "--frames", str(frames), "--out",
                              str(tmp_path / "m.json")])
    assert fit.exit_code == 0, fit.output


@pytest.mark.parametrize("args, message", [
    (["--policy", "nope"], "unknown policy 'nope'"),
    (["--episodes", "0"], "episodes=0: must be an integer >= 1"),
    (["--preset", "nope"], "unknown preset 'nope'"),
    (["--config", "[1]"], "--config must be a JSON object"),
    (["--policy", "keep", "--episodes", "1"], "no episode had a lane change"),
])
def test_cli_bad_input_exits_2(tmp_path, args, message) -> None:
    out = tmp_path / "f.csv"
    res = runner.invoke(app, ["intent", "record", "--out", str(out), *args])
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert not out.exists()


def test_cli_unwritable_output_exits_2_before_running(tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for flag in ("--out", "--cases", "--series"):
        other = ["--out", str(tmp_path / "ok.csv")] if flag != "--out" else []
        res = runner.invoke(app, ["intent", "record", "--episodes", "1", *other,
                                  flag, str(blocker / "x.csv")])
        assert res.exit_code == 2, res.output
        assert "a_file is a file, not a folder" in res.output and f"{flag}: " in res.output
    res = runner.invoke(app, ["intent", "record", "--episodes", "1", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "is a folder" in res.output
    assert not (tmp_path / "ok.csv").exists()


def test_record_and_fit_are_deterministic() -> None:
    a = record_interactions(3, "merge", seed=11).frames
    b = record_interactions(3, "merge", seed=11).frames
    assert a.equals(b)
    ma, mb = (model_to_dict(fit_model(t, t["label"])) for t in (a, b))
    assert ma == mb
    assert np.isfinite(a[["SVO", "RA", "RV", "RD"]].to_numpy()).all()


def test_cli_preset_is_applied_as_make_config_does(tmp_path) -> None:
    """`--preset P --config C` records what `{"preset": P, **C}` records; the config is parsed
    by the shared `env_config_overrides` (a bad one: exit 2 naming the option)."""
    from socialdrive.sim.batch.interactions import record_batch_interactions

    out = tmp_path / "f.csv"
    cfg = '{"tv_passer_max_decel": 3.0, "tv_reaction_time": [0.5, 1.5]}'
    res = runner.invoke(app, ["intent", "record", "--backend", "batch", "--episodes", "4",
                              "--preset", "paper-case-2", "--config", cfg, "--out", str(out)])
    assert res.exit_code == 0, res.output
    want = record_batch_interactions(4, "merge", 0, {"preset": "paper-case-2",
                                                     "tv_passer_max_decel": 3.0,
                                                     "tv_reaction_time": [0.5, 1.5]})
    got = pd.read_csv(out)
    assert (got["label"] == "passing").all()
    np.testing.assert_allclose(got["RD"].to_numpy(), want.frames["RD"].to_numpy())
    res = runner.invoke(app, ["intent", "record", "--preset", "nope", "--out", str(out)])
    assert res.exit_code == 2
    assert "--preset/--config: unknown preset 'nope'" in res.output
    assert "paper-case-1" in res.output and "paper-case-2" in res.output
    res = runner.invoke(app, ["intent", "record", "--config", "{bad", "--out", str(out)])
    assert res.exit_code == 2 and "is not JSON" in res.output


def test_record_features_paper_res_adds_only_the_res_column(tmp_path) -> None:
    out = tmp_path / "f.csv"
    res = runner.invoke(app, ["intent", "record", "--backend", "batch", "--episodes", "3",
                              "--features", "paper+res", "--out", str(out)])
    assert res.exit_code == 0, res.output
    got = pd.read_csv(out)
    assert list(got.columns) == [*FRAME_COLUMNS, "RES"] and got["RES"].notna().all()
    from socialdrive.sim.batch.interactions import record_batch_interactions

    plain = record_batch_interactions(3, "merge", 0).frames
    pd.testing.assert_frame_equal(got[list(FRAME_COLUMNS)], plain, check_dtype=False)
    res = runner.invoke(app, ["intent", "record", "--features", "nope", "--out", str(out)])
    assert res.exit_code == 2 and "allowed: paper, paper+res" in res.output
