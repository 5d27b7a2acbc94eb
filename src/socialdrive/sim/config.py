"""The lane-change scenario's configuration: defaults, presets and validation.

A config is a flat dict of keys (see `DEFAULTS`).  Keys that describe an initial
condition take either a number (fixed) or a pair ``[low, high]`` (sampled uniformly
per episode).  `validate_config` rejects unknown keys and values out of range with a
`ValueError` that names the key and the allowed range.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.bounds import POSITIVE_INTEGER, Bound, integer, number
from socialdrive.sim.constants import (
    INTENTIONS,
    OBSTACLE_LENGTH,
    PASSING,
    VEHICLE_LENGTH,
    YIELDING,
)
from socialdrive.sim.tv_models.registry import DEFAULT_TV_MODEL, check_tv_model
from socialdrive.text import shown

#: keys sampled per episode: number or [low, high]
RANGE_KEYS = (
    "av_speed",
    "fv_gap",
    "fv_speed",
    "tv_gap",
    "tv_speed",
    "tv_reaction_time",
)

DEFAULTS: dict[str, Any] = {
    # road and timing
    "lanes_count": 3,
    "simulation_frequency": 10,  # Hz; 0.1 s matches NGSIM's frame period
    "policy_frequency": 2,  # Hz; one decision every 0.5 s
    "duration": 15.0,  # s; truncation
    "destination": 300.0,  # m travelled by the AV; termination
    # the x at which the AV's start lane ends (the centre of a 2 m x 2 m highway-env Obstacle
    # there, as merge-v0 places it); None: the lane never ends
    "av_lane_end": None,
    # initial conditions (the AV is in the rightmost lane, FV ahead of it, TV behind in the adjacent lane)
    "av_x": 80.0,  # m
    "av_speed": [28.0, 32.0],  # m/s
    "av_target_speeds": [20.0, 25.0, 30.0],  # m/s, DiscreteMetaAction's set points
    "fv_gap": [40.0, 60.0],  # m, FV centre ahead of the AV centre
    "fv_speed": [22.0, 27.0],  # m/s
    "tv_gap": [5.0, 25.0],  # m, TV centre behind the AV centre (negative: ahead)
    "tv_speed": [36.0, 44.0],  # m/s
    # the TV's hidden intention and social value orientation
    "p_yield": 16 / 36,  # the paper's NGSIM share of yielding cases
    "tv_intention": None,  # None: sample with p_yield; or "yielding" / "passing"
    "tv_svo_deg": None,  # None: sample from the class-conditional distribution below
    "svo_yielding_mean": 60.0,  # deg, prosocial
    "svo_yielding_std": 12.0,
    "svo_passing_mean": 5.0,  # deg, individualistic
    "svo_passing_std": 5.0,
    "tv_reaction_time": [0.3, 0.8],  # s, perception delay of the TV
    # the TV driver model (see docs/tv-models.md): a key of the registry of
    # `socialdrive.sim.tv_models`, then the svo model's parameters
    "tv_model": DEFAULT_TV_MODEL,  # "svo": the paper's SVO utility
    "tv_other_weight": 2.0,  # kappa: curvature of U_other relative to U_self
    "tv_engage_ahead": 15.0,  # m, the TV stops yielding once its centre is this far ahead of the AV
    "tv_max_yield_decel": 6.0,  # m/s^2
    "tv_yield_gap": 10.0,  # m, bumper gap the TV aims to open behind the AV
    "tv_yield_horizon": 2.0,  # s
    "tv_anticipation": 1.0,  # merge pressure felt from an AV stuck behind a slower leader
    "tv_constrained_headway": 3.0,  # s, the AV counts as stuck below this time gap to its leader
    "tv_signal_offset": 0.25,  # m, lateral offset toward the TV's lane that reads as a signal
    "tv_signal_lateral_speed": 0.25,  # m/s, lateral speed toward the TV's lane that reads as a signal
    "tv_passer_max_decel": None,  # m/s^2, a passing TV's braking bound; None: IDM's (up to 6)
    "tv_passer_delayed_leader": False,  # True: a passing TV follows the cut-in AV reaction_time late
    "tv_max_decel": None,  # m/s^2, every TV's braking bound (its car following too); None: IDM's (6)
    # what the AV's sensors get wrong (socialdrive.sim.noise): std of the observed other vehicles'
    "obs_noise_position": 0.0,  # m, x and y
    "obs_noise_speed": 0.0,  # m/s, vx and vy
    # a stream of target-lane vehicles (docs/scenario.md, "A stream of TVs"): TV 0 as above,
    # TV j >= 1 behind TV j-1 at a lognormal time headway (bumper gap over its own speed)
    # h = max(tv_headway_min, tv_headway_median * exp(tv_headway_sigma * z)), z standard normal
    "tv_count": 1,
    "tv_headway_median": 1.5,  # s
    "tv_headway_sigma": 0.5,
    "tv_headway_min": 0.5,  # s
    # observation (highway-env Kinematics keys)
    "observation": {
        "type": "FastKinematics",
        "features": ["x", "y", "vx", "vy"],
        "vehicles_count": 3,
        "see_behind": True,
        "normalize": True,
        "absolute": False,
        "clip": True,
        "order": "sorted",
    },
    # rendering
    "screen_width": 800,
    "screen_height": 200,
    "scaling": 5.0,
    "centering_position": [0.4, 0.5],
    "preset": None,
}

#: the passers of the new presets (docs/scenario.md, "Presets"): NGSIM's new
#: followers brake at most 2.49 m/s^2 (median of 37; p10-p90 1.47-3.25) and start 1.1 s after
#: the lane change (median; the sim's reaction range 0.5-1.5 s)
ASSERTIVE_PASSERS: dict[str, Any] = {
    "tv_passer_max_decel": 2.5,
    "tv_passer_delayed_leader": True,
    "tv_reaction_time": [0.5, 1.5],
    # and no TV brakes harder than NGSIM's strongest tenth of new followers (p10 -3.25), its
    # car following included; IDM's authority, 6 m/s^2, is beyond every one of the 37 measured
    "tv_max_decel": 3.25,
}
#: NGSIM US-101 time headways (results/calibration/headways.md): lognormal median 1.45 s,
#: sigma 0.49, the 2nd percentile 0.52 s as the floor
NGSIM_HEADWAYS: dict[str, Any] = {
    "tv_headway_median": 1.45,
    "tv_headway_sigma": 0.49,
    "tv_headway_min": 0.52,
}
DENSE_TV_COUNT = 4
#: US-101's merge in NGSIM (results/calibration/us101_parameters.md; docs/scenario.md, "The
#: us101 preset"): the uniform ranges match the sample's p10 and p90 (or, for the reaction
#: time, its p10 and median), the headways are the target lane's (lane 5) lognormal
US101_TV_COUNT = 8
US101_AV_X = 500.0  # m: the whole stream of eight starts on the road (lanes begin at x = 0)
US101: dict[str, Any] = {
    **ASSERTIVE_PASSERS,  # the passers' bound and delayed leader: not calibrated, an axis to map
    "av_x": US101_AV_X,
    "av_lane_end": US101_AV_X + 211.0,  # lane 6's length in the sample (187.9 to 399.1 m)
    "av_speed": [12.0, 21.5],  # lane 6's speeds, p10-p90 12.99-20.50
    "av_target_speeds": [0.0, 4.0, 8.0, 12.0, 16.0, 20.0],  # 0: the AV can stop at the lane end
    "fv_gap": [20.5, 112.0],  # centres: lane 6's bumper gaps (p10-p90 24.6-98.0 m) + 5 m
    "fv_speed": [12.0, 21.5],  # the FV is lane 6's leader: lane 6's speeds
    "tv_gap": [0.0, 25.0],  # one stream spacing at the median: 5 m + 1.42 s x 14 m/s
    "tv_speed": [9.5, 19.0],  # lane 5's speeds, p10-p90 10.42-18.01
    "tv_headway_median": 1.42,  # lane 5's lognormal
    "tv_headway_sigma": 0.5,
    "tv_headway_min": 0.56,  # lane 5's 2nd percentile
    "tv_reaction_time": [0.0, 2.2],  # the onsets' p10 0.10 and median 1.10 s
    "tv_max_decel": 4.9,  # the new followers' strongest tenth from d v_Vel / dt (p10 -4.89)
    "tv_count": US101_TV_COUNT,
    "duration": 30.0,  # s: the lane end at ~15 s, as long again to wait there
    # the AV, the FV, the eight TVs and the lane end's obstacle (a row of the observation)
    "observation": {"vehicles_count": 3 + US101_TV_COUNT},
}

PRESETS: dict[str, dict[str, Any]] = {
    # today's default world, by name (the paper's Table II set-up)
    "paper": {},
    # one TV; the passers assertive (bounded, late) as NGSIM's followers
    "interactive": dict(ASSERTIVE_PASSERS),
    # a stream of four TVs at NGSIM headways, the same passers; the AV far enough down the road
    # that the whole stream starts on it (lanes begin at x = 0); the observation holds them all
    "dense": {**ASSERTIVE_PASSERS, **NGSIM_HEADWAYS, "tv_count": DENSE_TV_COUNT, "av_x": 600.0,
              "observation": {"vehicles_count": 2 + DENSE_TV_COUNT}},
    # US-101's congested mandatory merge: the AV's lane ends 211 m ahead, a stream of eight
    # TVs at NGSIM's speeds and headways beside it
    "us101": US101,
    # Paper, Section VII, case 1: AV at 80 m and 30 m/s, FV 50 m ahead at 25 m/s,
    # a yielding TV 10 m behind at 42 m/s.
    "paper-case-1": {
        "av_x": 80.0,
        "av_speed": 30.0,
        "fv_gap": 50.0,
        "fv_speed": 25.0,
        "tv_gap": 10.0,
        "tv_speed": 42.0,
        "tv_intention": YIELDING,
        "tv_svo_deg": 60.0,
        "tv_reaction_time": 0.5,
    },
    # Case 2: the same, with a passing TV at 40 m/s.
    "paper-case-2": {
        "av_x": 80.0,
        "av_speed": 30.0,
        "fv_gap": 50.0,
        "fv_speed": 25.0,
        "tv_gap": 10.0,
        "tv_speed": 40.0,
        "tv_intention": PASSING,
        "tv_svo_deg": 5.0,
        "tv_reaction_time": 0.5,
    },
}

# key -> the bound (`socialdrive.bounds`) of numbers and of both ends of a range
_BOUNDS: dict[str, Bound] = {
    "simulation_frequency": number(1, 100),
    "policy_frequency": number(0.1, 100),
    "duration": number(0.5, 600),
    "destination": number(1, 10000),
    "av_x": number(0, 5000),
    "av_lane_end": number(0, 9000, lo_incl=False),
    "av_speed": number(0, 40),
    "fv_gap": number(6, 500),
    "fv_speed": number(0, 40),
    "tv_gap": number(-500, 500),  # m; negative: TV 0 ahead of the AV
    "tv_speed": number(0, 50),
    "p_yield": number(0, 1),
    "tv_svo_deg": number(0, 90),
    "svo_yielding_mean": number(0, 90),
    "svo_yielding_std": number(0, 90),
    "svo_passing_mean": number(0, 90),
    "svo_passing_std": number(0, 90),
    "tv_reaction_time": number(0, 5),
    "tv_other_weight": number(0, 100),
    "tv_engage_ahead": number(0, 200),
    "tv_max_yield_decel": number(0, 10),
    "tv_yield_gap": number(0, 200),
    "tv_yield_horizon": number(0.1, 30),
    "tv_anticipation": number(0, 1),
    "tv_constrained_headway": number(0, 30),
    "tv_signal_offset": number(0, 4),
    "tv_signal_lateral_speed": number(0, 10),
    "tv_passer_max_decel": number(0, 10, lo_incl=False),
    "tv_max_decel": number(0, 10, lo_incl=False),
    "tv_headway_median": number(0, 10, lo_incl=False),
    "tv_headway_sigma": number(0, 3),
    "tv_headway_min": number(0, 10),
    "scaling": number(0.1, 100),
    "obs_noise_position": number(0, 10),
    "obs_noise_speed": number(0, 10),
}

#: None: tv_svo_deg sampled from the class-conditional distribution; tv_passer_max_decel unbounded
_NULLABLE = {"tv_svo_deg", "tv_passer_max_decel", "tv_max_decel", "av_lane_end"}

_OBS_KEYS = {
    "type",
    "features",
    "vehicles_count",
    "see_behind",
    "normalize",
    "absolute",
    "clip",
    "order",
    "features_range",
}
_OBS_TYPES = ("FastKinematics", "Kinematics")
_OBS_FEATURES = ("presence", "x", "y", "vx", "vy")


def stream_gaps(config: Mapping[str, Any], tv_gap0, speeds, z):
    """The TVs' centre distances behind the AV at reset, shape (n, k), for both backends.

    TV 0 at `tv_gap0` (n,); TV j >= 1 (speeds (n, k), standard normals z (n, k - 1)) behind TV j-1
    at the time headway h = max(tv_headway_min, tv_headway_median exp(tv_headway_sigma z)) over
    its own speed: gap_j = gap_{j-1} + VEHICLE_LENGTH + h_{j-1} speed_j.
    """
    speeds = np.asarray(speeds, dtype=float)
    h = np.maximum(config["tv_headway_min"], config["tv_headway_median"]
                   * np.exp(config["tv_headway_sigma"] * np.asarray(z, dtype=float)))
    gap0 = np.asarray(tv_gap0, dtype=float)[:, None]
    return np.concatenate([gap0, gap0 + np.cumsum(VEHICLE_LENGTH + h * speeds[:, 1:], axis=1)], axis=1)


def preset_names() -> list[str]:
    return sorted(PRESETS)


def make_config(overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Defaults, then the preset named in ``overrides["preset"]``, then the other overrides; validated."""
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(DEFAULTS))
    if unknown:
        raise ValueError(
            f"unknown config key(s) {unknown}; allowed keys: {sorted(DEFAULTS)}"
        )
    config = {k: (dict(v) if isinstance(v, dict) else v) for k, v in DEFAULTS.items()}
    preset = overrides.get("preset")
    if preset is not None:
        _check_preset(preset)
        for key, value in PRESETS[preset].items():
            config[key] = ({**config["observation"], **value} if key == "observation"
                           else value)
    for key, value in overrides.items():
        if key == "observation" and isinstance(value, Mapping):
            config["observation"] = {**config["observation"], **value}
        else:
            config[key] = value
    validate_config(config)
    return config


def _check_number(key: str, value: Any) -> float:
    if not _ANY_NUMBER.admits(value):
        raise ValueError(f"config key {key!r} must be a finite number, got {shown(value)}")
    bound = _BOUNDS.get(key, _ANY_NUMBER)
    if not bound.admits(value):
        raise ValueError(f"config key {key!r} = {shown(value)} is out of range; allowed "
                         f"{bound.interval()}")
    return float(value)


_ANY_NUMBER = number()
#: the integer keys and their bounds (the picture's size in pixels: every frame is held in
#: memory until the video is written)
_INTEGERS: dict[str, Bound] = {"lanes_count": integer(2, 10), "tv_count": integer(1, 8),
                               "screen_width": integer(16, 4096),
                               "screen_height": integer(16, 4096)}
_UNITS = {"screen_width": " (pixels)", "screen_height": " (pixels)"}


def _check_integer(key: str, value: Any) -> None:
    bound = _INTEGERS[key]
    if not bound.admits(value):
        raise ValueError(f"config key {key!r} = {shown(value)}; allowed integers "
                         f"{bound.interval()}{_UNITS.get(key, '')}")


def range_of(key: str, value: Any) -> tuple[float, float]:
    """A number or [low, high] as a validated (low, high) pair."""
    if isinstance(value, list | tuple):
        if len(value) != 2:
            raise ValueError(f"config key {key!r} must be a number or [low, high], got {shown(value)}")
        low, high = (_check_number(key, v) for v in value)
        if low > high:
            raise ValueError(f"config key {key!r}: low {low} > high {high}")
        return low, high
    v = _check_number(key, value)
    return v, v


def validate_config(config: Mapping[str, Any]) -> None:
    """Raise ValueError naming the key and the allowed range for anything out of place."""
    unknown = sorted(set(config) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown config key(s) {unknown}; allowed keys: {sorted(DEFAULTS)}")
    _check_integer("lanes_count", config["lanes_count"])
    _check_integer("tv_count", config["tv_count"])
    for key in _BOUNDS:  # every bounded key: a range, a nullable number, or a number
        if key in RANGE_KEYS:
            range_of(key, config[key])
        elif key not in _NULLABLE or config[key] is not None:
            _check_number(key, config[key])
    sim_f, pol_f = config["simulation_frequency"], config["policy_frequency"]
    ratio = sim_f / pol_f
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(
            f"config keys 'simulation_frequency' ({sim_f}) and 'policy_frequency' ({pol_f}) "
            "contradict: the first must be a whole multiple of the second"
        )
    _check_lane_end(config)
    if not isinstance(config["tv_passer_delayed_leader"], bool):
        raise ValueError(f"config key 'tv_passer_delayed_leader' = "
                         f"{shown(config['tv_passer_delayed_leader'])}; allowed: True or False")
    check_tv_model(config["tv_model"])
    if config["tv_intention"] not in (None, *INTENTIONS):
        raise ValueError(
            f"config key 'tv_intention' = {shown(config['tv_intention'])}; allowed: None, {list(INTENTIONS)}"
        )
    speeds = config["av_target_speeds"]
    if (not isinstance(speeds, list | tuple) or len(speeds) < 2
            or any(not isinstance(s, int | float) or isinstance(s, bool) for s in speeds)
            or any(b <= a for a, b in zip(speeds, speeds[1:], strict=False))
            or not 0 <= speeds[0] or speeds[-1] > 40):
        raise ValueError(
            f"config key 'av_target_speeds' = {shown(speeds)}; allowed: an increasing list of at least "
            "two speeds in [0, 40] m/s"
        )
    if config["preset"] is not None:
        _check_preset(config["preset"])
    _validate_rendering(config)
    _validate_observation(config["observation"])
    if ((config["obs_noise_position"] or config["obs_noise_speed"])
            and config["observation"].get("type") != "FastKinematics"):
        raise ValueError("config keys 'obs_noise_position'/'obs_noise_speed' need "
                         "'observation.type' = 'FastKinematics' (highway-env's pandas "
                         "'Kinematics' observation has no noise)")


def _check_lane_end(config: Mapping[str, Any]) -> None:
    """The lane end must leave room for the AV and the FV at their start (bumper behind the
    obstacle's rear face, at any `fv_gap`)."""
    end = config["av_lane_end"]
    if end is None:
        return
    front = config["av_x"] + range_of("fv_gap", config["fv_gap"])[1] + VEHICLE_LENGTH / 2
    if not front < end - OBSTACLE_LENGTH / 2:
        raise ValueError(
            f"config keys 'av_lane_end' ({shown(end)}) and 'av_x' + 'fv_gap' contradict: the "
            f"lane end must be ahead of the FV's front bumper at its largest gap ({front:g} m) "
            f"plus the obstacle's half length ({OBSTACLE_LENGTH / 2:g} m)")


def _check_preset(preset: Any) -> None:
    if not isinstance(preset, str) or preset not in PRESETS:
        raise ValueError(f"unknown preset {shown(preset)} (key 'preset'); allowed: None or one name "
                         f"of {preset_names()}")


def _validate_rendering(config: Mapping[str, Any]) -> None:
    """The render keys fail here, not as a pygame error at the first render."""
    for key in ("screen_width", "screen_height"):
        _check_integer(key, config[key])
    pos = config["centering_position"]
    if (not isinstance(pos, list | tuple) or len(pos) != 2
            or not all(_FRACTION.admits(p) for p in pos)):
        raise ValueError(f"config key 'centering_position' = {shown(pos)}; allowed [x, y], two "
                         "numbers in [0, 1] (fractions of the screen)")


_FRACTION = number(0, 1)


def _validate_observation(obs: Any) -> None:
    if not isinstance(obs, Mapping):
        raise ValueError(f"config key 'observation' must be a dict, got {shown(obs)}")
    unknown = sorted(set(obs) - _OBS_KEYS)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in config 'observation'; allowed: {sorted(_OBS_KEYS)}")
    if obs.get("type") not in _OBS_TYPES:
        raise ValueError(f"config 'observation.type' = {shown(obs.get('type'))}; allowed: {list(_OBS_TYPES)}")
    feats = obs.get("features", [])
    if not feats or any(f not in _OBS_FEATURES for f in feats):
        raise ValueError(f"config 'observation.features' = {shown(feats)}; allowed a subset of {list(_OBS_FEATURES)}")
    count = obs.get("vehicles_count", 3)
    if not POSITIVE_INTEGER.admits(count):
        raise ValueError(f"config 'observation.vehicles_count' = {shown(count)}; allowed integers >= 1")
    if obs.get("order", "sorted") != "sorted":
        raise ValueError("config 'observation.order': only 'sorted' is supported")
