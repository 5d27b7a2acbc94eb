"""Numbers in messages are plain Python text (socialdrive.text), also where numpy values
reach a config or a hyperparameter check."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.sim.config import make_config
from socialdrive.text import plain_number, shown


def test_plain_number():
    assert [plain_number(v) for v in (np.float64(10.5), np.int64(-1), 90.0000001, np.inf)] \
        == ["10.5", "-1", "90.0000001", "inf"]


def test_shown_unwraps_numpy_inside_containers():
    assert shown([np.float64(0.5), (np.int64(2), "a")]) == "[0.5, (2, 'a')]"
    assert shown({"k": np.array(3)}) == "{'k': 3}"
    assert shown(np.bool_(True)) == "True"


@pytest.mark.parametrize("config", [{"tv_speed": np.float64(-5.0)},
                                    {"tv_speed": [np.float64(45.0), np.float64(40.0)]},
                                    {"lanes_count": np.int64(99)}])
def test_config_errors_show_plain_numbers(config):
    with pytest.raises(ValueError) as e:
        make_config(config)
    assert "np." not in str(e.value) and "config key" in str(e.value)


def test_hyperparameter_errors_show_plain_numbers():
    with pytest.raises(ValueError) as e:
        TABLE_I.replace(gamma=np.float64(1.5))
    assert "np." not in str(e.value) and "gamma=1.5" in str(e.value)
