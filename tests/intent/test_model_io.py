"""Model file contract: JSON + bifxml round trip and every rejected input."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyagrum as gum
import pytest

from socialdrive.features.interaction import FEATURES
from socialdrive.intent.labels import CLASSES
from socialdrive.intent.model import IntentModel, fit_model
from socialdrive.intent.model_io import (
    bifxml_path,
    load_bayesnet,
    load_model,
    model_to_dict,
    save_model,
)
from socialdrive.intent.posterior import posterior_yield
from socialdrive.intent.synthetic import synthetic_frames


@pytest.fixture(scope="module")
def model() -> IntentModel:
    df = synthetic_frames(12, separation=1.0, seed=3)
    return fit_model(df, df["label"], k=7)


def test_json_round_trip_is_exact(model: IntentModel, tmp_path: Path) -> None:
    json_path, bif = save_model(model, tmp_path / "model.json")
    assert bif == tmp_path / "model.bifxml" == bifxml_path(json_path)
    loaded = load_model(json_path)
    np.testing.assert_array_equal(loaded.prior, model.prior)
    assert (loaded.k, loaded.p1, loaded.p2) == (model.k, model.p1, model.p2)
    for n in FEATURES:
        a, b = loaded.variables[n], model.variables[n]
        np.testing.assert_array_equal(a.edges, b.edges)
        np.testing.assert_array_equal(a.cpt, b.cpt)
        assert a.gaussian == b.gaussian
    ev = np.random.default_rng(0).normal(size=(100, 4)) * [20, 1, 3, 8] + [45, 0, 0, 5]
    ev[:, 0] = np.clip(ev[:, 0], 0.0, 90.0)  # an SVO angle lies in [0, 90]
    np.testing.assert_array_equal(posterior_yield(loaded, ev), posterior_yield(model, ev))


def test_json_layout(model: IntentModel, tmp_path: Path) -> None:
    save_model(model, tmp_path / "m.json")
    data = json.loads((tmp_path / "m.json").read_text())
    assert set(data["prior"]) == {"yielding", "passing"}
    assert data["prior"]["yielding"] == pytest.approx(model.prior[1])
    assert data["k"] == 7 and data["p1"] == 0.01 and data["p2"] == 0.99
    for n in FEATURES:
        v = data["variables"][n]
        assert len(v["edges"]) == 8
        assert set(v["gaussian"]) == set(CLASSES)
        assert set(v["gaussian"]["yielding"]) == {"mu", "sigma"}
        assert all(len(v["cpt"][c]) == 7 for c in CLASSES)


def test_bifxml_loads_with_pyagrum(model: IntentModel, tmp_path: Path) -> None:
    save_model(model, tmp_path / "model.json")
    bn = gum.loadBN(str(tmp_path / "model.bifxml"))
    assert set(bn.names()) == {"I", *FEATURES}
    np.testing.assert_allclose(bn.cpt("I").toarray(), model.prior, atol=1e-6)
    for n in FEATURES:
        np.testing.assert_allclose(bn.cpt(n).toarray(), model.variables[n].cpt, atol=1e-6)
    # posterior from the loaded file agrees with the JSON model to bifxml's precision
    ie = gum.LazyPropagation(bn)
    ie.setEvidence({"SVO": 3, "RA": 0, "RV": 6, "RD": 2})
    ie.makeInference()
    p_file = ie.posterior("I").toarray()[1]
    bins = {"SVO": 3, "RA": 0, "RV": 6, "RD": 2}
    ev = {n: [0.5 * (model.variables[n].edges[b] + model.variables[n].edges[b + 1])]
          for n, b in bins.items()}
    assert p_file == pytest.approx(posterior_yield(model, ev)[0], abs=1e-5)
    assert load_bayesnet(tmp_path / "model.json").size() == 5


def test_atomic_write_leaves_no_temp_files(model: IntentModel, tmp_path: Path) -> None:
    save_model(model, tmp_path / "model.json")
    save_model(model, tmp_path / "model.json")  # overwrite
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.bifxml", "model.json"]


def test_save_refuses_bifxml_path(model: IntentModel, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="JSON"):
        save_model(model, tmp_path / "model.bifxml")


# ---- bad inputs: each names the file and the key -------------------------------------------

def _write(tmp_path: Path, model: IntentModel, edit: Callable[[dict[str, Any]], None]) -> Path:
    data = model_to_dict(model)
    edit(data)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    return p


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(d: dict[str, Any]) -> None:
        *head, last = path.split(".")
        for key in head:
            d = d[key]
        d[last] = value
    return edit


def _delete(path: str) -> Callable[[dict[str, Any]], None]:
    def edit(d: dict[str, Any]) -> None:
        *head, last = path.split(".")
        for key in head:
            d = d[key]
        del d[last]
    return edit


BAD_CASES = [
    ("missing prior", _delete("prior"), "prior: missing key"),
    ("missing prior class", _delete("prior.passing"), "prior.passing: missing key"),
    ("prior not normalised", _set("prior.passing", 0.9), "prior: probabilities must sum"),
    ("missing k", _delete("k"), "k: missing key"),
    ("k bool", _set("k", True), "k: expected an integer"),
    ("k zero", _set("k", 0), "k: expected an integer"),
    ("missing p1", _delete("p1"), "p1: missing key"),
    ("p1 > p2", _set("p1", 0.995), "p1/p2"),
    ("p2 string", _set("p2", "0.99"), "p2: expected a finite number"),
    ("missing variables", _delete("variables"), "variables: missing key"),
    ("missing variable", _delete("variables.RV"), "variables.RV: missing key"),
    ("missing edges", _delete("variables.SVO.edges"), "variables.SVO.edges: missing key"),
    ("short edges", _set("variables.RA.edges", [0.0, 1.0]), "variables.RA.edges: expected 8"),
    ("edges not list", _set("variables.RA.edges", 3), "variables.RA.edges: expected a list"),
    ("non-increasing edges", _set("variables.RD.edges", [0, 1, 2, 2, 3, 4, 5, 6]),
     "variables.RD.edges: edges must be strictly increasing"),
    ("edge null", _set("variables.RD.edges", [0, 1, 2, None, 3, 4, 5, 6]),
     "variables.RD.edges[3]: expected a finite number"),
    ("missing gaussian", _delete("variables.SVO.gaussian"), "variables.SVO.gaussian: missing"),
    ("missing sigma", _delete("variables.SVO.gaussian.yielding.sigma"),
     "variables.SVO.gaussian.yielding.sigma: missing key"),
    ("negative sigma", _set("variables.SVO.gaussian.passing.sigma", -1.0),
     "variables.SVO.gaussian.passing.sigma: must be > 0"),
    ("missing cpt", _delete("variables.RV.cpt"), "variables.RV.cpt: missing key"),
    ("missing cpt row", _delete("variables.RV.cpt.passing"),
     "variables.RV.cpt.passing: missing key"),
    ("short cpt row", _set("variables.RV.cpt.yielding", [0.5, 0.5]),
     "variables.RV.cpt.yielding: expected 7 numbers, got 2"),
    ("cpt not summing to 1", _set("variables.RV.cpt.yielding", [0.2] * 7),
     "variables.RV.cpt.yielding: probabilities must sum to 1"),
    ("cpt zero", _set("variables.RV.cpt.yielding", [1.0, 0, 0, 0, 0, 0, 0]),
     "variables.RV.cpt.yielding: probabilities must be > 0"),
]


@pytest.mark.parametrize("what,edit,message", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_model_files(model: IntentModel, tmp_path: Path, what: str,
                         edit: Callable[[dict[str, Any]], None], message: str) -> None:
    p = _write(tmp_path, model, edit)
    with pytest.raises(ValueError) as info:
        load_model(p)
    assert str(p) in str(info.value)
    assert message in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="model file not found") as info:
        load_model(tmp_path / "nope.json")
    assert "nope.json" in str(info.value)


def test_corrupt_json(tmp_path: Path) -> None:
    p = tmp_path / "corrupt.json"
    p.write_text('{"prior": {"yielding": 0.5, ')
    with pytest.raises(ValueError, match="corrupt JSON") as info:
        load_model(p)
    assert str(p) in str(info.value)


def test_not_an_object(tmp_path: Path) -> None:
    p = tmp_path / "list.json"
    p.write_text("[1, 2]")
    with pytest.raises(ValueError, match="expected a JSON object"):
        load_model(p)


def test_missing_and_corrupt_bifxml(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="bifxml file not found"):
        load_bayesnet(tmp_path / "model.json")
    (tmp_path / "x.bifxml").write_text("<BIF><not closed")
    with pytest.raises(ValueError, match="cannot load"):
        load_bayesnet(tmp_path / "x.bifxml")
