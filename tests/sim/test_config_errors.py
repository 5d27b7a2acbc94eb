"""Bad configuration: a ValueError that names the key and the allowed range."""

from __future__ import annotations

import pytest

from socialdrive.sim.config import make_config
from socialdrive.sim.highway.policies import make_policy
from tests.sim.helpers import make_env


@pytest.mark.parametrize(("config", "words"), [
    ({"no_such_key": 1}, ["no_such_key", "allowed"]),
    ({"av_speed": -5}, ["av_speed", "[0", "40"]),
    ({"tv_speed": [45, 60]}, ["tv_speed", "50"]),
    ({"tv_gap": -501}, ["tv_gap", "[-500", "500]"]),  # negative: TV 0 ahead of the AV, allowed
    ({"tv_gap": [20, 10]}, ["tv_gap", "low"]),
    ({"lanes_count": 0}, ["lanes_count", "[2, 10]"]),
    ({"lanes_count": 2.5}, ["lanes_count"]),
    ({"preset": "paper-case-9"}, ["paper-case-9", "paper-case-1"]),
    ({"p_yield": 1.5}, ["p_yield", "[0", "1]"]),
    ({"tv_intention": "maybe"}, ["tv_intention", "yielding"]),
    ({"simulation_frequency": 10, "policy_frequency": 3}, ["simulation_frequency", "contradict"]),
    ({"av_speed": "fast"}, ["av_speed", "number"]),
    ({"av_target_speeds": [30, 20]}, ["av_target_speeds", "increasing"]),
    ({"observation": {"type": "Grayscale"}}, ["observation.type", "FastKinematics"]),
    ({"observation": {"bogus": 1}}, ["bogus", "observation"]),
    ({"tv_passer_max_decel": 0}, ["tv_passer_max_decel", "(0, 10]"]),  # a passer that never brakes
    ({"tv_passer_max_decel": 12.0}, ["tv_passer_max_decel", "(0, 10]"]),
    ({"tv_passer_max_decel": "soft"}, ["tv_passer_max_decel", "number"]),
    ({"tv_passer_delayed_leader": 1}, ["tv_passer_delayed_leader", "True or False"]),
    ({"tv_model": "sov"}, ["tv_model", "'sov'", "'svo'"]),
    ({"tv_count": 0}, ["tv_count", "[1, 8]"]),
    ({"tv_count": 9}, ["tv_count", "[1, 8]"]),
    ({"tv_count": 2.0}, ["tv_count", "integers"]),
    ({"tv_headway_median": 0}, ["tv_headway_median", "(0, 10]"]),
    ({"tv_headway_sigma": -0.1}, ["tv_headway_sigma", "[0, 3]"]),
    ({"tv_headway_min": 11}, ["tv_headway_min", "[0, 10]"]),
])
def test_bad_config_names_key(config, words):
    with pytest.raises(ValueError) as err:
        make_config(config)
    for w in words:
        assert w in str(err.value)
    with pytest.raises(ValueError):
        make_env(**config)


def test_unknown_policy():
    with pytest.raises(ValueError, match="unknown policy 'brave'.*merge"):
        make_policy("brave")


def test_preset_then_override():
    c = make_config({"preset": "paper-case-2", "tv_speed": 41.0})
    assert c["tv_speed"] == 41.0 and c["tv_intention"] == "passing"
