"""The declared bounds of settings (socialdrive.bounds) and their messages."""

import math

import pytest

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds, integer, number


@pytest.mark.parametrize(("bound", "good", "bad"), [
    (POSITIVE_INTEGER, [1, 2, 10**12], [0, -1, 1.0, True, "1", None, math.inf]),
    (integer(0, 899), [0, 899], [-1, 900, 3.5]),
    (number(0.0, 1.0, hi_incl=False), [0, 0.0, 0.999, 1e-300], [1, 1.0, -1e-9, math.nan, False]),
    (number(0.0, lo_incl=False), [1e-12, 5, 1e300], [0, 0.0, -2, math.inf, -math.inf]),
])
def test_admits(bound, good, bad):
    assert all(bound.admits(v) for v in good), good
    assert not any(bound.admits(v) for v in bad), bad


def test_allowed_text_names_the_range_with_its_open_and_closed_ends():
    assert POSITIVE_INTEGER.allowed() == "an integer >= 1"
    assert number(0.0, 1.0, hi_incl=False).allowed() == "a finite number in [0.0, 1.0)"
    assert number(0.0, lo_incl=False).allowed() == "a finite number > 0.0"
    assert integer(2, 10).interval() == "[2, 10]"
    assert number(hi=5, hi_incl=False).allowed() == "a finite number < 5"


def test_check_bounds_names_the_key_the_value_and_the_range():
    bounds = {"episodes": POSITIVE_INTEGER, "seed": integer(0, 899)}
    check_bounds({"episodes": 3, "seed": 0}, bounds)
    with pytest.raises(ValueError, match=r"^setting seed=900: must be an integer in \[0, 899\]$"):
        check_bounds({"episodes": 3, "seed": 900}, bounds)


def test_the_settings_validate_at_construction():
    from socialdrive.runs.job import EvalSettings
    from socialdrive.runs.train import TrainSettings
    from socialdrive.studies.learners.reproduce import ReproduceSettings

    with pytest.raises(ValueError, match=r"setting episodes=0: must be an integer >= 1"):
        EvalSettings(episodes=0)
    with pytest.raises(ValueError, match=r"setting num_envs=2.5: must be an integer >= 1"):
        EvalSettings(num_envs=2.5)
    with pytest.raises(ValueError, match=r"setting seed=900: must be an integer in \[0, 899\]"):
        TrainSettings("DQN", seed=900)
    with pytest.raises(ValueError, match=r"setting checkpoint_every=True: must be an integer"):
        TrainSettings("DQN", checkpoint_every=True)
    with pytest.raises(ValueError, match=r"setting jobs=0: must be an integer >= 1"):
        ReproduceSettings(jobs=0)


def test_numpy_numbers_are_numbers_and_bools_are_not():
    import numpy as np

    assert POSITIVE_INTEGER.admits(np.int64(3)) and not POSITIVE_INTEGER.admits(np.float64(3.0))
    assert not POSITIVE_INTEGER.admits(True) and not POSITIVE_INTEGER.admits(np.bool_(True))
    with pytest.raises(ValueError, match=r"setting num_envs=0: must be an integer >= 1"):
        check_bounds({"num_envs": np.int64(0)}, {"num_envs": POSITIVE_INTEGER})
