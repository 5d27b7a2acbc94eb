"""`intent record` on a stream of TVs: a case is the AV and the TV it merges in front
of (its new follower at the lane-change frame), or the nearest TV ahead when none is behind."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from socialdrive.sim.batch.vector_env import BatchVectorEnv
from socialdrive.sim.highway.env import LaneChangeEnv
from socialdrive.sim.interactions import STREAM_CASE_COLUMNS, as_case_log, case_tv

#: two TVs faster than the AV: under `oracle` it merges in front of TV 0 or of TV 1, under
#: `cautious` behind both
K = 2
CFG = {"tv_count": K, "tv_gap": [0.0, 10.0], "tv_speed": [30.0, 34.0], "av_speed": [20.0, 24.0],
       "tv_headway_median": 1.5, "p_yield": 0.5}


def _log(av_x, tvs):
    """A one-frame log: the AV at av_x, TV j at tvs[j]."""
    cols = {"av_x": [av_x], "av_lane": [2], "tv_x": [tvs[0]], "tv_speed": [30.0]}
    for j, x in enumerate(tvs[1:], start=1):
        cols |= {f"tv{j}_x": [x], f"tv{j}_speed": [30.0 + j]}
    return pd.DataFrame(cols)


@pytest.mark.parametrize(("av_x", "tvs", "want"), [
    (0.0, [30.0, -4.0, -12.0], (1, True)),  # the nearest behind, not TV 0
    (0.0, [-3.0, -3.0, -9.0], (0, True)),  # a tie: the first in stream order
    (0.0, [8.0, 0.0, -1.0], (1, True)),  # dx = 0 counts as behind
    (0.0, [30.0, 12.0, 5.0], (2, False)),  # none behind: the nearest ahead, the new leader
    (0.0, [5.0], (0, False)), (0.0, [-5.0], (0, True)),  # one TV: always TV 0
])
def test_case_tv(av_x, tvs, want):
    assert case_tv(_log(av_x, tvs), 0) == want


def test_as_case_log_swaps_tv_0_and_tv_j():
    log = _log(0.0, [30.0, -4.0, -12.0])
    w = as_case_log(log, 2)
    assert (w["tv_x"].iloc[0], w["tv_speed"].iloc[0]) == (-12.0, 32.0)
    assert (w["tv2_x"].iloc[0], w["tv2_speed"].iloc[0]) == (30.0, 30.0)
    assert w["tv1_x"].iloc[0] == -4.0 and as_case_log(log, 0) is log


def _by_hand(rows: list[dict], lc: int) -> tuple[int, bool]:
    xs = [rows[lc]["tv_x"]] + [rows[lc][f"tv{j}_x"] for j in range(1, K)]
    behind = [j for j in range(K) if xs[j] <= rows[lc]["av_x"]]
    if behind:
        return max(behind, key=lambda j: (xs[j], -j)), True
    return min(range(K), key=lambda j: (xs[j], j)), False


def _drawn(backend, seed):
    """Each TV's intention and SVO in the episode of `seed`, from a fresh reset."""
    if backend == "highway":
        env = LaneChangeEnv(CFG)
        env.reset(seed=seed)
        return list(env.tv_intentions), list(env.scenario["tv_svo_deg"])
    env = BatchVectorEnv(1, CFG)
    _, info = env.reset(seed=seed)  # env 0 draws from the stream of seed + 0
    return info["tv_intentions"][0].split(","), list(env.sim.svos[0])


@pytest.mark.parametrize(("backend", "policy", "episodes", "kind"), [
    ("batch", "oracle", 16, (1, True)), ("batch", "cautious", 8, (1, False)),
    ("highway", "oracle", 6, (1, True)), ("highway", "cautious", 4, (1, False))])
def test_record_on_a_stream_cases_the_new_follower(backend, policy, episodes, kind, monkeypatch):
    """`kind`: a (case_tv, case_tv_is_follower) the record must hold: TV 1 as the new follower
    (a gap behind TV 0), or as the new leader (no TV behind at the lane change)."""
    import socialdrive.sim.batch.interactions as batch_rec
    import socialdrive.sim.highway.interactions as hw_rec

    module = batch_rec if backend == "batch" else hw_rec
    logs = []  # every episode's raw frame log, in episode order

    def spy(log):
        logs.append(log.copy())
        return real(log)

    real = module.stream_case
    monkeypatch.setattr(module, "stream_case", spy)
    if backend == "batch":
        r = batch_rec.record_batch_interactions(episodes, policy, seed=0, config=CFG)
    else:
        r = hw_rec.record_interactions(episodes, policy, seed=0, config=CFG)
    assert list(r.cases.columns) == list(STREAM_CASE_COLUMNS)
    assert len(logs) == r.episodes and len(r.cases) >= 2
    for case in r.cases.itertuples():
        rows = logs[case.case_id].to_dict("records")
        lc = case.lc_frame
        assert rows[lc]["av_lane"] != rows[0]["av_lane"]  # the first frame in the new lane
        assert all(row["av_lane"] == rows[0]["av_lane"] for row in rows[:lc])
        j, follower = _by_hand(rows, lc)
        assert (case.case_tv, case.case_tv_is_follower) == (j, follower)
        intentions, svos = _drawn(backend, case.seed)
        assert case.label == intentions[j] and case.tv_svo_deg == pytest.approx(svos[j])
        role = "tv" if j == 0 else f"tv{j}"
        at_lc = r.frames[(r.frames["case_id"] == case.case_id) & (r.frames["frame"] == lc)].iloc[0]
        assert at_lc["label"] == intentions[j]
        assert at_lc["RD"] == pytest.approx(rows[lc]["av_x"] - rows[lc][f"{role}_x"], abs=1e-9)
        assert at_lc["RV"] == pytest.approx(rows[lc]["av_speed"] - rows[lc][f"{role}_speed"],
                                            abs=1e-9)
        assert at_lc["RA"] == pytest.approx(rows[lc]["av_acc"] - rows[lc][f"{role}_acc"], abs=1e-9)
        assert case.tv_ahead_at_end == (rows[-1][f"{role}_x"] > rows[-1]["av_x"])
    assert kind in set(zip(r.cases["case_tv"], r.cases["case_tv_is_follower"], strict=True))
    assert "new follower in" in r.summary()


def test_stream_record_with_res_and_one_tv_unchanged():
    from socialdrive.sim.batch.interactions import record_batch_interactions

    r = record_batch_interactions(6, "merge", seed=0, config=CFG, feature_set="paper+res")
    assert np.isfinite(r.frames["RES"]).all() and len(r.cases) > 0
    one = record_batch_interactions(6, "merge", seed=0)
    assert "case_tv" not in one.cases.columns and "stream" not in one.summary()


def test_res_of_a_stream_case_follows_the_tv_ahead_in_its_lane():
    """The case's TV (TV 1) has TV 0 ahead of it in its lane, the AV and FV in the next lane:
    RES is the IDM residual toward TV 0 (the k = 1 recorder knew only the AV and the FV)."""
    from socialdrive.features.residual import RES, residual_acceleration
    from socialdrive.sim.interactions import features_from_log

    n = 3
    log = pd.DataFrame({"av_x": [0.0, 2.0, 4.0], "av_speed": [20.0] * n, "av_lane": [2] * n,
                        "fv_x": [30.0, 32.0, 34.0], "fv_speed": [20.0] * n, "fv_lane": [2] * n,
                        "tv_x": [25.0, 28.0, 31.0], "tv_speed": [30.0] * n, "tv_lane": [1] * n,
                        "tv_acc": [0.0] * n,
                        "tv1_x": [-10.0, -7.1, -4.2], "tv1_speed": [29.0, 29.0, 28.5],
                        "tv1_lane": [1] * n, "tv1_acc": [-1.0, -2.0, -1.5]})
    w = as_case_log(log, 1)
    gap = log["tv_x"].to_numpy() - log["tv1_x"].to_numpy()
    want = residual_acceleration(log["tv1_speed"].to_numpy(), log["tv1_acc"].to_numpy(), 29.0,
                                 np.ones(n, bool), gap, log["tv_speed"].to_numpy())
    np.testing.assert_allclose(features_from_log(w, (RES,))[RES], want, rtol=0, atol=1e-12)
