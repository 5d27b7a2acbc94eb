"""Impossible inputs of the intention model are refused with a clear error: an
unbounded number of bins, an SVO angle outside [0, 90] degrees (or an infinite value) as
evidence or in a frames table, a model file of another format or version; and the numbers
in the messages are plain (never ``np.float64(...)``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.intent.frames_table import read_frames
from socialdrive.intent.model import IntentModel, fit_model
from socialdrive.intent.model_io import load_model, model_to_dict, save_model
from socialdrive.intent.posterior import bin_indices, log_likelihood_ratio, posterior_yield
from socialdrive.intent.synthetic import synthetic_frames
from socialdrive.intent.temporal import posterior_sequence

runner = CliRunner()
FRAMES = synthetic_frames(6, 21, separation=1.5, seed=4)


@pytest.fixture(scope="module")
def model() -> IntentModel:
    return fit_model(FRAMES, FRAMES["label"], k=6)


@pytest.fixture
def frames_csv(tmp_path: Path) -> Path:
    p = tmp_path / "frames.csv"
    FRAMES.to_csv(p, index=False)
    return p


@pytest.fixture
def model_json(model: IntentModel, tmp_path: Path) -> Path:
    return save_model(model, tmp_path / "model.json")[0]


# --- bins ---------------------------------------------------------------------------------

@pytest.mark.parametrize("k", [1001, 10**6])
def test_fit_model_refuses_too_many_bins(k):
    with pytest.raises(ValueError, match=rf"k \(bins per evidence variable\) must be an "
                                         rf"integer in 1\.\.1000, got {k}$"):
        fit_model(FRAMES, FRAMES["label"], k=k)


def test_the_largest_k_is_accepted():
    assert fit_model(FRAMES, FRAMES["label"], k=1000).variables["RD"].cpt.shape == (2, 1000)


@pytest.mark.parametrize("command", ["fit", "evaluate"])
def test_cli_refuses_too_many_bins_before_any_work(frames_csv, tmp_path, command):
    out = tmp_path / ("m.json" if command == "fit" else "r.md")
    res = runner.invoke(app, ["intent", command, "--frames", str(frames_csv), "--k", "1001",
                              "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert ("error: --k (bins per evidence variable) must be an integer in 1..1000, got 1001"
            in res.output)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames.csv"]


def test_a_model_file_with_too_many_bins(model, tmp_path):
    data = model_to_dict(model)
    data["k"] = 1001
    p = tmp_path / "big.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"big\.json: k: expected an integer in 1\.\.1000, "
                                         r"got 1001"):
        load_model(p)


# --- evidence range -----------------------------------------------------------------------

def _ev(svo: float, ra: float = 0.0, rv: float = 0.0, rd: float = 5.0) -> dict:
    return {"SVO": [svo], "RA": [ra], "RV": [rv], "RD": [rd]}


@pytest.mark.parametrize("fn", [posterior_yield, log_likelihood_ratio, bin_indices,
                                lambda m, e: posterior_sequence(m, e, "filter")],
                         ids=["posterior_yield", "log_likelihood_ratio", "bin_indices",
                              "posterior_sequence"])
@pytest.mark.parametrize("svo", [90.5, 120.0, -0.1, -45.0, np.inf])
def test_the_library_refuses_an_svo_outside_0_90(model, fn, svo):
    with pytest.raises(ValueError, match=r"evidence SVO: 1 value\(s\) outside its range, "
                                         rf"the first {svo:g}.*allowed: in \[0, 90\] deg"):
        fn(model, _ev(svo))


@pytest.mark.parametrize("name", ["RA", "RV", "RD"])
def test_the_library_refuses_infinite_evidence(model, name):
    ev = _ev(45.0)
    ev[name] = [1.0, -np.inf]
    ev["SVO"] = [45.0, 45.0]
    with pytest.raises(ValueError, match=rf"evidence {name}: 1 value\(s\) .*the first -inf "
                                         r"\(index \(1,\)\); allowed: a finite number"):
        posterior_yield(model, ev)


def test_the_ends_of_the_range_and_missing_values_are_accepted(model):
    # 0 and 90 lie in the edge bins, as any SVO beyond the fitted support does
    edges = model.variables["SVO"].edges
    assert 0.0 < edges[0] and edges[-1] < 90.0
    p = posterior_yield(model, {"SVO": [0.0, 90.0, np.nan], "RA": 0.0, "RV": 0.0, "RD": 5.0})
    assert np.isfinite(p).all()
    np.testing.assert_array_equal(bin_indices(model, _ev(0.0))[0], bin_indices(
        model, _ev(edges[0] - 1e-9))[0])


@pytest.mark.parametrize(("option", "value", "message"), [
    ("--svo", "120", "error: --svo 120: outside the range of SVO; allowed: in [0, 90] deg"),
    ("--svo", "-3", "error: --svo -3: outside the range of SVO; allowed: in [0, 90] deg"),
    ("--svo", "90.0000001", "error: --svo 90.0000001: outside the range of SVO"),  # not "90"
    ("--rd", "inf", "error: --rd inf: outside the range of RD; allowed: a finite number"),
])
def test_cli_posterior_refuses_out_of_range_evidence(model_json, option, value, message):
    args = {"--svo": "45", "--ra": "0", "--rv": "0", "--rd": "5", option: value}
    res = runner.invoke(app, ["intent", "posterior", "--model", str(model_json),
                              *[x for kv in args.items() for x in kv]])
    assert res.exit_code == 2, res.output
    assert message in res.output, res.output


def test_cli_posterior_accepts_the_range(model_json):
    for svo in ("0", "90"):
        res = runner.invoke(app, ["intent", "posterior", "--model", str(model_json),
                                  "--svo", svo, "--ra", "0", "--rv", "0", "--rd", "5"])
        assert res.exit_code == 0, res.output


def test_a_frames_table_with_an_svo_outside_0_90(tmp_path):
    df = FRAMES.copy()
    df.loc[25, "SVO"] = 135.0
    df.loc[40, "SVO"] = -1.0
    p = tmp_path / "f.csv"
    df.to_csv(p, index=False)
    with pytest.raises(ValueError) as info:
        read_frames(p)
    message = str(info.value)
    assert message.startswith(f"{p}: column 'SVO' has 2 value(s) outside [0, 90] degrees, "
                              f"the first 135 (case {df.case_id[25]}, frame "
                              f"{df.frame[25]})"), message
    res = runner.invoke(app, ["intent", "fit", "--frames", str(p), "--out",
                              str(tmp_path / "m.json")])
    assert res.exit_code == 2 and "column 'SVO' has 2 value(s) outside [0, 90]" in res.output


# --- model file format and version --------------------------------------------------------

@pytest.mark.parametrize(("key", "value", "message"), [
    ("format", "other-model", "format: found 'other-model', expected "
                              "'socialdrive-intent-model'"),
    ("format", None, "format: missing key"),
    ("version", 2, "version: found 2, expected 1"),
    ("version", "1", "version: found '1', expected 1"),
    ("version", True, "version: found True, expected 1"),
    ("version", None, "version: missing key"),
])
def test_a_model_file_of_another_format_or_version(model, tmp_path, key, value, message):
    data = model_to_dict(model)
    if value is None:
        del data[key]
    else:
        data[key] = value
    p = tmp_path / "m.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ValueError) as info:
        load_model(p)
    assert str(info.value).startswith(f"{p}: {message}"), str(info.value)
    res = runner.invoke(app, ["intent", "posterior", "--model", str(p), "--svo", "45",
                              "--ra", "0", "--rv", "0", "--rd", "5"])
    assert res.exit_code == 2 and f"error: {p}: {message}" in res.output


# --- plain numbers in messages ------------------------------------------------------------

def test_model_file_edge_error_shows_plain_numbers(model, tmp_path):
    data = model_to_dict(model)
    data["variables"]["RD"]["edges"] = [0, 1, 2, 2.5, 2.5, 4, 5]
    p = tmp_path / "m.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ValueError) as info:
        load_model(p)
    message = str(info.value)
    assert "np." not in message
    assert "(edge 4 = 2.5 <= edge 3 = 2.5)" in message, message


def test_series_error_shows_a_plain_case_id(tmp_path):
    from socialdrive.studies.intention.plot_cases import plot_all

    df = FRAMES.assign(case_id=FRAMES["case_id"].str[4:].astype(int))  # numeric case ids
    series = pd.DataFrame({"case_id": [999], "frame": [0], "ego_x": [0.0], "ego_v": [0.0],
                           "ego_a": [0.0], "tv_x": [0.0], "tv_v": [0.0], "tv_a": [0.0]})
    with pytest.raises(ValueError) as info:
        plot_all(df, tmp_path, series)
    message = str(info.value)
    assert "np." not in message and message == "series table has no rows for case 0", message
