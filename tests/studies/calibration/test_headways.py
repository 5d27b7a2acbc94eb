"""NGSIM time headways (socialdrive.studies.calibration.headways) on hand-made scenes in feet, the
lognormal fit against scipy and a loop bootstrap, and the `ngsim headways` CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.ngsim.store import build_store
from socialdrive.studies.calibration.headways import (
    HEADWAY_COLUMNS,
    LANE_CHANGE_COLUMNS,
    HeadwayRule,
    fit_groups,
    fit_lognormal,
    leader_rows,
    lognormal_quantiles,
    measure_headways,
    parse_lanes,
    weighted_quantiles,
)
from tests.cli.refusal import refused
from tests.ngsim.scenes import finish, lanes_with_change, track, write_csv

runner = CliRunner()
FT = 0.3048


def stream_scene() -> pd.DataFrame:
    """Frames 100..130 (sampled: 100, 110, 120, 130).

    Lane 2: 1 (front 1000 ft, 50 ft/s, 15 ft), 2 (940 ft, 50 ft/s), 3 (850 ft, 40 ft/s, 20 ft).
    2's bumper gap 1000 - 15 - 940 = 45 ft, headway 45/50 = 0.9 s; 3's gap to 2 is
    940 + 50 t - 15 - 850 - 40 t = 75 + 10 t ft, headway (75 + 10 t) / 40 s.
    Lane 3: 4 behind 5, both at 0.5 ft/s (0.15 m/s: stopped, dropped).
    Lane 4: 8 alone, its Preceding set to 99 (not in the file).  Lane 7: 6 (not a main lane).
    """
    df = finish([
        track(1, 100, 130, 2, 1000.0, 50.0), track(2, 100, 130, 2, 940.0, 50.0),
        track(3, 100, 130, 2, 850.0, 40.0, length_ft=20.0),
        track(4, 100, 130, 3, 500.0, 0.5), track(5, 100, 130, 3, 600.0, 0.5),
        track(8, 100, 130, 4, 700.0, 40.0), track(6, 100, 130, 7, 400.0, 30.0)])
    df.loc[df["Vehicle_ID"] == 8, "Preceding"] = 99
    return df


@pytest.fixture
def stream_csv(tmp_path: Path) -> Path:
    return write_csv(stream_scene(), tmp_path / "stream.csv")


def test_hand_worked_headways(stream_csv):
    t = measure_headways(build_store(stream_csv))
    h = t.headways.sort_values(["vehicle_id", "frame"], ignore_index=True)
    assert list(h.columns) == list(HEADWAY_COLUMNS)
    assert list(h["vehicle_id"]) == [2] * 4 + [3] * 4
    assert list(h["frame"]) == [100, 110, 120, 130] * 2
    assert list(h["leader_id"]) == [1] * 4 + [2] * 4
    secs = np.arange(4.0)
    assert np.allclose(h["gap_m"], np.r_[np.full(4, 45 * FT), (75 + 10 * secs) * FT])
    assert np.allclose(h["v_mps"], np.r_[np.full(4, 50 * FT), np.full(4, 40 * FT)])
    assert np.allclose(h["headway_s"], np.r_[np.full(4, 0.9), (75 + 10 * secs) / 40])
    assert t.counts == {
        "rows in the lanes": 6 * 31, "rows on the sampled frames": 6 * 4,
        "no Preceding": 8,  # vehicles 1 and 5
        "leader not in the file at that frame": 4, "leader in another lane": 0,
        "follower slower than 1 m/s": 4, "bumper gap <= 0": 0, "headways kept": 8,
        "vehicles": 2, "lane changes into the lanes with a follower": 0}
    assert t.lane_changes.empty and t.lc_stream.empty


def test_lanes_and_sampling_interval(stream_csv):
    store = build_store(stream_csv)
    t = measure_headways(store, HeadwayRule(lanes=(2,), sample_frames=1))
    assert len(t.headways) == 2 * 31 and set(t.headways["lane"]) == {2}
    with pytest.raises(ValueError, match="no rows in lanes 5,6"):
        measure_headways(store, HeadwayRule(lanes=(5, 6)))
    with pytest.raises(ValueError, match="no measurable headway"):
        measure_headways(store, HeadwayRule(lanes=(3, 4)))


def test_leader_rows_find_the_preceding_vehicle(stream_csv):
    store = build_store(stream_csv)
    lead = leader_rows(store)
    vid = store["vehicle_id"]
    for vehicle, leader in ((2, 1), (3, 2), (4, 5)):
        rows = np.flatnonzero(vid == vehicle)
        assert (vid[lead[rows]] == leader).all()
        assert (store["frame"][lead[rows]] == store["frame"][rows]).all()
    assert (lead[np.isin(vid, [1, 5, 6, 8])] == -1).all()


def lane_change_scene() -> pd.DataFrame:
    """Frames 100..170.  Lane 2: 1 (1000 ft, 50 ft/s), 2 (940 ft, 50 ft/s), 3 (850 ft, 40 ft/s,
    20 ft).  Changer 7 (920 ft, 45 ft/s, 15 ft) in lane 1 for 40 frames, then lane 2: the
    lane-change point is frame 140 (t = 4 s): 7's front at 1100, 2's at 1140, 3's at 1010.

    Accepted gap (3 -> 7): 1100 - 15 - 1010 = 75 ft, 75/40 = 1.875 s.  Lead gap (7 -> 2):
    1140 - 15 - 1100 = 25 ft, 25/45 s.  Entered gap (3 -> 2 at frame 139, t = 3.9):
    940 + 195 - 15 - 850 - 156 = 114 ft, 114/40 = 2.85 s.  The target-lane stream at frame 139:
    2 -> 1 (0.9 s) and 3 -> 2 (2.85 s)."""
    return finish([
        track(1, 100, 170, 2, 1000.0, 50.0), track(2, 100, 170, 2, 940.0, 50.0),
        track(3, 100, 170, 2, 850.0, 40.0, length_ft=20.0),
        track(7, 100, 170, lanes_with_change(40, 31, 1, 2), 920.0, 45.0)])


def test_hand_worked_lane_change_gaps(tmp_path):
    t = measure_headways(build_store(write_csv(lane_change_scene(), tmp_path / "lc.csv")))
    lc = t.lane_changes
    assert list(lc.columns) == list(LANE_CHANGE_COLUMNS) and len(lc) == 1
    r = lc.iloc[0]
    assert (r.ego_id, r.lc_frame, r.from_lane, r.to_lane, r.follower_id) == (7, 140, 1, 2, 3)
    assert r.accepted_gap_m == pytest.approx(75 * FT)
    assert r.accepted_headway_s == pytest.approx(1.875)
    assert r.lead_gap_m == pytest.approx(25 * FT)
    assert r.lead_headway_s == pytest.approx(25 / 45)
    assert r.entered_gap_m == pytest.approx(114 * FT)
    assert r.entered_headway_s == pytest.approx(2.85)
    s = t.lc_stream.sort_values("vehicle_id")
    assert list(s["vehicle_id"]) == [2, 3] and (s["frame"] == 139).all()
    assert np.allclose(s["headway_s"], [0.9, 2.85]) and (s["lc_index"] == 0).all()
    names = [n for n, _ in fit_groups(t, n_boot=50)]
    assert {"target lane at lane changes", "accepted (lag) gap", "entered gap"} <= set(names)


def test_lognormal_fit_equals_scipy():
    rng = np.random.default_rng(3)
    h = np.exp(rng.normal(0.4, 0.5, size=500))
    f = fit_lognormal(h, n_boot=100)
    s, loc, scale = stats.lognorm.fit(h, floc=0)
    assert loc == 0
    assert f.sigma == pytest.approx(s, rel=1e-6)
    assert f.median == pytest.approx(scale, rel=1e-6)
    qs = (0.02, 0.5, 0.9)
    assert np.allclose(lognormal_quantiles(f, qs), stats.lognorm(s, scale=scale).ppf(qs))
    with pytest.raises(ValueError, match="all > 0"):
        fit_lognormal(np.r_[h, 0.0])


def test_weighted_quantiles_equal_numpy_inverted_cdf():
    rng = np.random.default_rng(1)
    qs = (0.01, 0.02, 0.05, 0.25, 0.5, 0.75, 0.95)
    for n in (1, 7, 50, 333):
        x = np.sort(rng.lognormal(size=n))
        w = rng.integers(0, 4, size=n)
        w[0] += 1  # at least one
        got = weighted_quantiles(x, w, qs)
        assert np.array_equal(got, np.quantile(np.repeat(x, w), qs, method="inverted_cdf")), n


def test_bootstrap_resamples_vehicles_like_a_loop():
    """The intervals equal those of a plain loop that draws vehicles and pools their rows."""
    rng = np.random.default_rng(7)
    groups = np.repeat(np.arange(12), rng.integers(1, 9, size=12))
    h = np.exp(rng.normal(0, 0.5, size=12)[groups] + rng.normal(0, 0.2, size=len(groups)))
    qs = (0.05, 0.5)
    f = fit_lognormal(h, groups, quantiles=qs, n_boot=300, seed=5, block=64)
    order = np.argsort(h, kind="stable")
    hs, gs = h[order], groups[order]
    _, code = np.unique(gs, return_inverse=True)
    loop = np.random.default_rng(5)
    med, sd, q = [], [], []
    for _ in range(300):
        pick = loop.integers(0, 12, size=12)
        x = np.concatenate([hs[code == k] for k in pick])
        med.append(np.exp(np.log(x).mean()))
        sd.append(np.log(x).std())
        q.append(np.quantile(x, qs, method="inverted_cdf"))
    q = np.array(q)
    assert np.allclose(f.median_ci, np.quantile(med, [0.025, 0.975]))
    assert np.allclose(f.sigma_ci, np.quantile(sd, [0.025, 0.975]))
    for j, qq in enumerate(qs):
        assert np.allclose(f.quantile_ci[qq], np.quantile(q[:, j], [0.025, 0.975]))
    # clustered data: resampling vehicles gives a wider interval than resampling rows
    rows = fit_lognormal(h, None, n_boot=300, seed=5)
    assert np.diff(f.median_ci)[0] > np.diff(rows.median_ci)[0]


def test_parse_lanes():
    assert parse_lanes("1..5") == (1, 2, 3, 4, 5)
    assert parse_lanes("3, 1,2") == (1, 2, 3)
    assert parse_lanes("1..2,5") == (1, 2, 5)
    for bad in ("", "a", "5..1", "0..3", "1-5", "100"):
        with pytest.raises(ValueError, match="--lanes"):
            parse_lanes(bad)


def test_cli_writes_its_files(tmp_path):
    path = write_csv(lane_change_scene(), tmp_path / "lc.csv")
    out = tmp_path / "hw"
    res = runner.invoke(app, ["ngsim", "headways", str(path), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "headways.csv", "headways.md", "headways.png", "headways_lc.csv"]
    table = pd.read_csv(out / "headways.csv")
    assert list(table.columns) == list(HEADWAY_COLUMNS) and (table["headway_s"] > 0).all()
    assert len(pd.read_csv(out / "headways_lc.csv")) == 1
    md = (out / "headways.md").read_text()
    assert "command: " in md and "revision: " in md and "tv_headway_median" in md


def test_cli_bad_input_exits_2(tmp_path, stream_csv):
    refused(["ngsim", "headways", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o")],
            "none.csv", absent="wrote")
    ramp = stream_scene()
    ramp = ramp[ramp["Lane_ID"] == 7]
    refused(["ngsim", "headways", str(write_csv(ramp, tmp_path / "ramp.csv")), "--out",
             str(tmp_path / "o")], "no rows in lanes 1-5", "lanes in the file: [7]",
            absent="wrote")
    refused(["ngsim", "headways", str(stream_csv), "--out", str(tmp_path / "o"), "--lanes",
             "x"], "--lanes", absent="wrote")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    refused(["ngsim", "headways", str(stream_csv), "--out", str(a_file)], "is a file",
            absent="wrote")
    assert not (tmp_path / "o").exists()
