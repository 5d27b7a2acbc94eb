"""The TV driver model chosen by the config key ``tv_model``: a model defined here, registered,
drives the TVs of both backends; an unknown key is refused naming it and the registered ones."""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive import make_vec
from socialdrive.sim.actions import IDLE
from socialdrive.sim.config import DEFAULTS, make_config
from socialdrive.sim.policies import POLICIES, REFERENCE_POLICIES, SCRIPTED_POLICIES
from socialdrive.sim.tv_models import (
    SVOModel,
    TVInputs,
    register_tv_model,
    tv_model_class,
    tv_model_names,
    unregister_tv_model,
)
from tests.cli.refusal import refused

SLOW_DOWN_TO = 39.05  # m/s
DECEL = 1.0  # m/s^2


class BrakeToSpeed:
    """Brakes at DECEL while faster than SLOW_DOWN_TO, then holds its speed; ignores the AV
    and its own leader (reads only `inputs.speed`)."""

    @classmethod
    def from_config(cls, config):
        return cls()

    def acceleration(self, inputs: TVInputs) -> np.ndarray:
        return np.where(np.asarray(inputs.speed) > SLOW_DOWN_TO, -DECEL, 0.0)


KEY = "test-brake-to-speed"


@pytest.fixture
def toy():
    register_tv_model(KEY, BrakeToSpeed)
    yield KEY
    unregister_tv_model(KEY)


# A TV at 40 m/s, 20 m behind an AV that keeps its lane; the stream's TVs at the same speed.
# 10 frames of 0.1 s at -1 m/s^2 take it to 39.0 m/s (below 39.05: it holds it from then on), so
# after 4 policy steps (20 frames, 2 s) it drives at 39.0 m/s and has moved
# 0.1 * sum_{i<10} (40 - 0.1 i) + 10 * 0.1 * 39.0 = 39.55 + 39.0 = 78.55 m
# (the position advances by the speed before each frame's update).
SCENE = {"tv_speed": 40.0, "tv_gap": 20.0, "av_speed": 30.0, "fv_gap": 50.0, "fv_speed": 25.0,
         "tv_intention": "yielding", "tv_svo_deg": 60.0}
STEPS = 4
SPEED_AFTER = 39.0
MOVED_AFTER = 78.55


@pytest.mark.parametrize("backend", ["batch", "highway"])
@pytest.mark.parametrize("tv_count", [1, 2])
def test_registered_model_drives_the_tvs(toy, backend, tv_count):
    n = 3 if backend == "batch" else 1
    env = make_vec(n, backend=backend, config={**SCENE, "tv_model": toy, "tv_count": tv_count},
                   seed=0)
    env.reset()
    x0 = env.interaction_state()["tv_x"].copy()
    for _ in range(STEPS):
        *_, term, trunc, _ = env.step(np.full(n, IDLE))
        assert not (term.any() or trunc.any())
    st = env.interaction_state()
    np.testing.assert_allclose(st["tv_v"], SPEED_AFTER, atol=1e-9)
    np.testing.assert_allclose(st["tv_x"] - x0, MOVED_AFTER, atol=1e-9)
    env.close()


@pytest.mark.parametrize("backend", ["batch", "highway"])
def test_default_model_is_not_the_toy(backend):
    """The same scene under the default model: the yielding TV's speed after 2 s is not the
    toy's (so the test above sees the model that the key names)."""
    env = make_vec(1, backend=backend, config=SCENE, seed=0)
    env.reset()
    for _ in range(STEPS):
        env.step(np.full(1, IDLE))
    assert abs(float(env.interaction_state()["tv_v"][0]) - SPEED_AFTER) > 0.1
    env.close()


def test_registry_keys():
    assert DEFAULTS["tv_model"] == "svo" and tv_model_class("svo") is SVOModel
    assert make_config()["tv_model"] == "svo"
    assert make_config({"preset": "dense"})["tv_model"] == "svo"


def test_registered_key_is_allowed_then_removed(toy):
    assert toy in tv_model_names() and "svo" in tv_model_names()
    assert make_config({"tv_model": toy})["tv_model"] == toy
    unregister_tv_model(toy)
    with pytest.raises(ValueError, match=toy):
        make_config({"tv_model": toy})


@pytest.mark.parametrize("bad", ["sov", "", 3, None])
def test_unknown_key_refused_naming_it_and_the_registered(toy, bad):
    with pytest.raises(ValueError) as err:
        make_config({"tv_model": bad})
    msg = str(err.value)
    assert "'tv_model'" in msg and repr(bad) in msg
    assert "'svo'" in msg and repr(toy) in msg


def test_cli_refuses_unknown_key_exit_2(toy):
    out = refused(["simulate", "--episodes", "2", "--config", '{"tv_model": "sov"}'],
                  "tv_model", "'sov'", "'svo'", repr(toy), absent="collision")
    assert "Traceback" not in out


def test_register_refuses_taken_key_and_non_models():
    class Other(BrakeToSpeed):
        pass

    with pytest.raises(ValueError, match="'svo'.*already registered"):
        register_tv_model("svo", Other)
    with pytest.raises(TypeError, match="acceleration"):
        register_tv_model("no-acceleration", type("NoAcc", (), {"from_config": classmethod(
            lambda cls, c: cls())}))
    assert "no-acceleration" not in tv_model_names()
    assert register_tv_model("svo", SVOModel) is SVOModel  # the same class again: a no-op


def test_decorator_form():
    try:
        @register_tv_model("test-decorated")
        class Decorated(BrakeToSpeed):
            pass

        assert tv_model_class("test-decorated") is Decorated
    finally:
        unregister_tv_model("test-decorated")


def test_scripted_policies_listed_once():
    assert list(SCRIPTED_POLICIES) == [*POLICIES, *REFERENCE_POLICIES]


def test_simulate_help_lists_every_preset_and_policy():
    from typer.testing import CliRunner

    from socialdrive.cli import app

    text = CliRunner().invoke(app, ["simulate", "--help"], env={"COLUMNS": "200"}).output
    for name in ("paper", "interactive", "dense", "paper-case-1", "paper-case-2",
                 "merge", "keep", "random", "trusting", "cautious", "wary", "oracle", "svo"):
        assert name in text, name
