"""The packaged default models: they load, they are valid, and refitting is deterministic."""

from __future__ import annotations

import json

import pyagrum as gum
import pytest

from socialdrive.intent import DEFAULT_MODELS, default_model_path, load_default_model
from socialdrive.intent.model_io import model_from_dict, model_to_dict
from socialdrive.intent.posterior import posterior_yield


@pytest.mark.parametrize("name", sorted(DEFAULT_MODELS))
def test_packaged_model_loads_and_is_valid(name: str) -> None:
    path = default_model_path(name)
    assert path.name == DEFAULT_MODELS[name] and path.is_file()
    model = load_default_model(name)  # validates every key
    assert model.k == 10 and set(model.variables) == set(model.features)
    assert model.features == (("SVO", "RA", "RV", "RD", "RES") if name == "interactive_res"
                              else ("SVO", "RA", "RV", "RD"))
    assert model_to_dict(model_from_dict(json.loads(path.read_text()))) == model_to_dict(model)
    bn = gum.loadBN(str(path.with_suffix(".bifxml")))
    assert bn.variable("I").labels() == ("passing", "yielding")
    p = posterior_yield(model, {"SVO": [45.0], "RA": [0.0], "RV": [0.0], "RD": [0.0],
                                "RES": [0.0]})
    assert 0.0 < float(p[0]) < 1.0


def test_default_is_sim() -> None:
    assert default_model_path() == default_model_path("sim")


def test_sim_model_separates_its_classes() -> None:
    m = load_default_model("sim")
    sv = m.variables["SVO"].gaussian
    # the simulator's yielding TVs brake for the AV: their SVO angle is the higher
    assert sv["yielding"].mu > sv["passing"].mu
    y = posterior_yield(m, {k: [m.variables[k].gaussian["yielding"].mu] for k in m.variables})
    p = posterior_yield(m, {k: [m.variables[k].gaussian["passing"].mu] for k in m.variables})
    assert float(y[0]) > 0.5 > float(p[0])


@pytest.mark.parametrize("bad", ["", "SIM", "highway", "intent_sim.json"])
def test_unknown_name(bad: str) -> None:
    with pytest.raises(ValueError, match="unknown default model .*known: \\['interactive_res', 'ngsim', 'sim'\\]"):
        default_model_path(bad)
    with pytest.raises(ValueError, match="unknown default model"):
        load_default_model(bad)
