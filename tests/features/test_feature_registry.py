"""The evidence-feature registry: a toy feature defined here, registered, and run end to end.

The toy feature GAP10 is the longitudinal gap AV minus TV in units of 10 m.  Registered, it
must be computed online (its ``step`` on the simulator's interaction state) and over a recorded
interaction (its ``trajectory`` on the frame log) with the same value, which is also the value
worked by hand from the vehicles' positions, on both simulator backends; its feature set
``paper+gap10`` must record it, fit a model and feed DQN-YI's observation.  An unknown name is
refused, naming it and the registered features.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import socialdrive
from socialdrive.agents.methods import Method, get_method, intention
from socialdrive.agents.observations import IntentionObservation, online_feature, state_keys
from socialdrive.features.evidence import (
    EVIDENCE_RANGE,
    EVIDENCE_UNITS,
    FEATURE_SETS,
    RECORDED_SERIES,
    EvidenceFeature,
    extra_features,
    feature_names,
    feature_sets_help,
    get_feature,
    register,
    registered_names,
    step_values,
    unregister,
)
from socialdrive.features.registry import BUILTIN_FEATURES
from socialdrive.intent import load_default_model
from socialdrive.intent.model import fit_model
from socialdrive.intent.model_io import load_model, save_model
from socialdrive.intent.posterior import posterior_yield
from socialdrive.runs.envs import make_method_env, resolve_model
from socialdrive.sim.batch.interactions import record_batch_interactions
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.constants import AV, FV, INTERACTION_STATE_KEYS, TV
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.interactions import features_from_log

TOY = "GAP10"
TOY_SET = "paper+gap10"
CONFIG = {"preset": "interactive"}


def _toy_feature() -> EvidenceFeature:
    return EvidenceFeature(
        TOY, (-np.inf, np.inf), "10 m", "the longitudinal gap AV minus TV in units of 10 m",
        ("av_x", "tv_x"),
        trajectory=lambda r: (r["av_x"] - r["tv_x"]) / 10.0,
        step=lambda s: (s["av_x"] - s["tv_x"]) / 10.0)


@pytest.fixture
def toy():
    feature = register(_toy_feature())
    try:
        yield feature
    finally:
        unregister(TOY)


def test_the_builtin_features_are_registered_and_the_lists_derive_from_them():
    assert registered_names()[:5] == ("SVO", "RA", "RV", "RD", "RES")
    assert [f.name for f in BUILTIN_FEATURES] == ["SVO", "RA", "RV", "RD", "RES"]
    assert dict(FEATURE_SETS) == {"paper": ("SVO", "RA", "RV", "RD"),
                                  "paper+res": ("SVO", "RA", "RV", "RD", "RES")}
    assert EVIDENCE_RANGE["SVO"] == (0.0, 90.0) and EVIDENCE_UNITS["RES"] == "m/s^2"
    # what the simulators' interaction_state() provides and a recording holds covers every
    # registered feature
    for f in BUILTIN_FEATURES:
        assert set(f.state_keys) <= set(INTERACTION_STATE_KEYS), f.name
        assert set(f.recorded_keys) <= set(RECORDED_SERIES), f.name


def test_a_registered_feature_joins_every_derived_list(toy):
    assert registered_names()[-1] == TOY
    assert FEATURE_SETS[TOY_SET] == ("SVO", "RA", "RV", "RD", TOY)
    assert feature_names(TOY_SET) == ("SVO", "RA", "RV", "RD", TOY)
    assert EVIDENCE_RANGE[TOY] == (-np.inf, np.inf) and EVIDENCE_UNITS[TOY] == "10 m"
    assert TOY in extra_features()
    assert f"{TOY_SET} (plus {TOY}, the longitudinal gap" in feature_sets_help()
    with pytest.raises(ValueError, match="already registered"):
        register(_toy_feature())


def test_an_unregistered_feature_leaves_the_lists():
    register(_toy_feature())
    unregister(TOY)
    assert TOY not in registered_names() and TOY_SET not in FEATURE_SETS
    assert TOY not in EVIDENCE_RANGE


def test_an_unknown_feature_is_refused_naming_it_and_the_registered_ones():
    with pytest.raises(ValueError) as err:
        get_feature("SPEED42")
    msg = str(err.value)
    assert "'SPEED42'" in msg and "registered: SVO, RA, RV, RD, RES" in msg
    with pytest.raises(ValueError, match=r"unknown evidence feature 'SPEED42'.*SVO, RA, RV, RD"):
        step_values(("RD", "SPEED42"), {"av_x": 1.0, "tv_x": 0.0})
    with pytest.raises(ValueError, match=r"'paper\+speed42': unknown feature set; allowed: "
                                         r"paper, paper\+res"):
        feature_names("paper+speed42")
    with pytest.raises(ValueError, match=r"--res.*unknown feature set"):
        feature_names("res", "--res")


def test_a_missing_state_key_is_named_with_the_feature(toy):
    with pytest.raises(ValueError, match=rf"lacks \['tv_x'\] \(needed for {TOY}\)"):
        step_values((TOY,), {"av_x": np.zeros(3)})


def test_toy_online_equals_recorded_and_hand_batch(toy):
    """Batch backend (`make_vec`): each env's first episode under `merge`; at every policy
    step the online GAP10 (of `interaction_state()`) equals the hand value from the state
    arrays (AV x minus TV x over 10) and the trajectory on the episode's frame log at that
    frame."""
    n = 5
    env = socialdrive.make_vec(n, backend="batch", config=CONFIG, seed=3)
    env.reset()
    sim = env.unwrapped.sim
    sim.record = True
    act = make_batch_policy("merge", seed=np.random.SeedSequence([3, 1]))
    frames = [{"x": sim.state.x.copy(), "speed": sim.state.v.copy(), "acc": sim.state.acc.copy(),
               "lane": sim.state.lane.copy()}]
    online = [online_feature(env.unwrapped.interaction_state(), TOY)]
    hand = [(sim.state.x[:, AV] - sim.state.x[:, TV]) / 10.0]
    live = np.ones(n, dtype=bool)
    ends = np.zeros(n, dtype=np.int64)
    while live.any():
        _, _, term, trunc, info = env.step(act(sim))
        frames += [{k: rec[k] for k in ("x", "speed", "acc", "lane")} for rec in sim.frame_records]
        done = term | trunc
        now = online_feature(info["interaction"], TOY)
        if done.any():
            final = online_feature(info["final_info"]["interaction"], TOY)
            now = np.where(done, final, now)
        online.append(now)
        # the vehicles' positions now, or for an env that just ended its episode's last frame
        # (the state already holds the next episode's first)
        x = np.where(done[:, None], frames[-1]["x"], sim.state.x)
        hand.append((x[:, AV] - x[:, TV]) / 10.0)
        ends[live & done] = len(frames)
        live &= ~done
    step = sim.frames
    checked = 0
    for i in range(n):
        log = pd.DataFrame({f"{role}_{f}": [fr[f][i, v] for fr in frames[:ends[i]]]
                            for role, v in (("av", AV), ("fv", FV), ("tv", TV))
                            for f in ("x", "speed", "acc", "lane")})
        recorded = features_from_log(log, (TOY,))[TOY][::step]
        got = np.array([online[s][i] for s in range(len(recorded))])
        by_hand = np.array([hand[s][i] for s in range(len(recorded))])
        np.testing.assert_array_equal(got, recorded, err_msg=f"env {i}")
        np.testing.assert_array_equal(got, by_hand, err_msg=f"env {i}")
        checked += len(got)
    assert checked > 5 * n
    assert np.ptp(np.concatenate(online)) > 0.5  # the gap moves: not a constant


def test_toy_online_equals_recorded_and_hand_highway(toy):
    """highway-env backend (`make_vec`): at every policy step of each env's first episode the
    online GAP10 equals the hand value from the vehicles' positions (``vehicle.position[0]``
    of the AV and the TV) and the trajectory on the env's frame log at its last frame."""
    n = 2
    env = socialdrive.make_vec(n, backend="highway", config={**CONFIG, "duration": 6}, seed=2)
    env.reset()
    bases = [e.unwrapped for e in env.envs]
    acts = [make_policy("merge", seed=2 + i) for i in range(n)]
    live = np.ones(n, dtype=bool)
    checked = 0

    def check(state, i):
        nonlocal checked
        base = bases[i]
        got = float(online_feature(state, TOY)[i])
        by_hand = (base.vehicle.position[0] - base.tv.position[0]) / 10.0
        recorded = features_from_log(pd.DataFrame(base.frame_log()), (TOY,))[TOY][-1]
        assert got == by_hand == recorded, (i, got, by_hand, recorded)
        checked += 1

    state = env.interaction_state()
    for i in range(n):
        check(state, i)
    while live.any():
        _, _, term, trunc, info = env.step(np.array([acts[i](bases[i]) for i in range(n)]))
        done = term | trunc
        for i in np.flatnonzero(live & ~done):
            check(info["interaction"], i)
        live &= ~done
    env.close()
    assert checked > 4 * n


def test_a_feature_set_with_it_records_fits_and_feeds_an_observation(toy, tmp_path):
    """``paper+gap10``: the recorder writes a GAP10 column (RD / 10 by hand), a model fits on
    it with the node and survives a save and load, the method's observation is the
    Kinematics matrix plus one P(yield) that takes GAP10 from the online state, and the
    methods refuse a model of another feature set naming the node."""
    rec = record_batch_interactions(40, "merge", 0, CONFIG, feature_set=TOY_SET)
    frames = rec.frames
    assert list(frames.columns[-2:]) == ["lc_frame", TOY]
    np.testing.assert_array_equal(frames[TOY], frames["RD"] / 10.0)
    model = fit_model(frames, frames["label"], feature_set=TOY_SET)
    assert model.features == ("SVO", "RA", "RV", "RD", TOY) and model.feature_set == TOY_SET
    path, _ = save_model(model, tmp_path / "gap10.json")
    model = load_model(path)
    assert model.feature_set == TOY_SET

    method = Method("DQN-YI+GAP10", "dqn", observation=intention(TOY_SET, "sim"))
    assert state_keys(model) == ("av_x_prev", "av_x", "tv_x_prev", "tv_x", "av_v", "tv_v",
                                 "av_a", "tv_a")
    env = make_method_env(method, 3, "batch", {**CONFIG, "duration": 3}, model)
    assert isinstance(env, IntentionObservation)
    base = socialdrive.make_vec(3, backend="batch", config={**CONFIG, "duration": 3})
    width = int(np.prod(base.single_observation_space.shape)) + 1
    obs, _ = env.reset(seed=4)
    assert obs.shape == (3, width) and env.single_observation_space.shape == (width,)
    moved = False
    for _ in range(4):
        obs, *_ = env.step(np.zeros(3, dtype=int))
        s = env.unwrapped.interaction_state()
        x = env.unwrapped.sim.state.x
        d_av = np.maximum(s["av_x"] - s["av_x_prev"], 0)
        d_tv = np.maximum(s["tv_x"] - s["tv_x_prev"], 0)
        # right after an autoreset both stand still (x_prev = x): 45 deg (eq. 2's limited ring)
        svo = np.where((d_av == 0) & (d_tv == 0), 45.0, np.degrees(np.arctan2(d_av, d_tv)))
        ev = {"SVO": svo,
              "RA": s["av_a"] - s["tv_a"], "RV": s["av_v"] - s["tv_v"],
              "RD": x[:, AV] - x[:, TV], TOY: (x[:, AV] - x[:, TV]) / 10.0}
        np.testing.assert_allclose(obs[:, -1], posterior_yield(model, ev), atol=1e-6)
        blind = posterior_yield(model, {**ev, TOY: np.full(3, np.nan)})
        moved |= bool(np.any(np.abs(obs[:, -1] - blind) > 1e-3))
    assert moved  # GAP10 reaches the observation: without it P(yield) differs

    with pytest.raises(ValueError, match=rf"DQN-YI\+GAP10 needs an intention model with the "
                                         rf"{TOY} node .*'paper'"):
        resolve_model(method, load_default_model("sim"))
    with pytest.raises(ValueError, match=rf"DQN-YI sees the paper's features.*with {TOY}"):
        resolve_model(get_method("DQN-YI"), model)
