"""The render keys and `preset` fail at config validation, with a ValueError naming
the key, the value and what is allowed, not as a pygame error (or a TypeError) later."""

from __future__ import annotations

import math

import pytest

from socialdrive.sim.config import make_config, validate_config
from tests.sim.helpers import make_env


@pytest.mark.parametrize("key", ["screen_width", "screen_height"])
@pytest.mark.parametrize("value", [0, -5, 800.5, 800.0, "800", None, True, 10**6, [800]])
def test_bad_screen_size(key, value):
    with pytest.raises(ValueError) as err:
        make_config({key: value})
    msg = str(err.value)
    assert repr(key) in msg and repr(value) in msg and "allowed integers [16, 4096]" in msg
    with pytest.raises(ValueError, match=key):
        make_env(**{key: value})  # the env validates at construction, before any render


@pytest.mark.parametrize("value", [[0.4], [0.4, 0.5, 0.6], [-0.1, 0.5], [0.4, 2], "middle",
                                   [0.4, math.nan], [True, 0.5], None])
def test_bad_centering_position(value):
    with pytest.raises(ValueError) as err:
        make_config({"centering_position": value})
    msg = str(err.value)
    assert "'centering_position'" in msg and repr(value) in msg and "[0, 1]" in msg


@pytest.mark.parametrize("value", [0, -1, "5", math.inf, 1e6])
def test_bad_scaling(value):
    with pytest.raises(ValueError, match=r"'scaling'"):
        make_config({"scaling": value})


@pytest.mark.parametrize("value", [["paper-case-1"], {"name": "paper-case-1"}, 1, True])
def test_preset_must_be_one_name(value):
    for check in (lambda: make_config({"preset": value}),
                  lambda: validate_config({**make_config(), "preset": value})):
        with pytest.raises(ValueError) as err:
            check()
        msg = str(err.value)
        assert "'preset'" in msg and repr(value) in msg and "paper-case-1" in msg


@pytest.mark.parametrize("config", [{"screen_width": 16, "screen_height": 4096},
                                    {"centering_position": [0, 1]},
                                    {"centering_position": (0.5, 0.5)}])
def test_edges_are_allowed(config):
    make_config(config)

