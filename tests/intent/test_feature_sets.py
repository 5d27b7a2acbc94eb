"""The named feature sets of the intention model: `paper` (default, every committed model) and
`paper+res` (the documented extension)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from socialdrive.cli import app
from socialdrive.intent.bayesnet import PyAgrumPosterior
from socialdrive.intent.default_models import default_model_path, load_default_model
from socialdrive.intent.frames_table import validate_frames
from socialdrive.intent.model import fit_model
from socialdrive.intent.model_io import load_model, model_to_dict, save_model
from socialdrive.intent.posterior import posterior_yield
from socialdrive.intent.synthetic import synthetic_frames
from socialdrive.studies.intention.crossval import EvalSettings, evaluate_frames

runner = CliRunner()
EVIDENCE = {"SVO": [10, 45, 60, 80, 40], "RA": [-3, 0, 2, 5, 0.5], "RV": [-10, 0, 5, -2, 1],
            "RD": [-30, 0, 20, 5, -5]}
#: posteriors of the packaged models at EVIDENCE, computed at 66f768f (before feature sets)
COMMITTED = {
    "sim": [0.0015722460295538572, 0.7534144955049354, 0.999999976383619, 0.9999999255414496,
            0.4556130186971835],
    "ngsim": [2.1660678426306055e-05, 0.9956218213684311, 1.0, 0.9999999977258733,
              0.7268834409713496],
}


@pytest.mark.parametrize("name", ["sim", "ngsim"])
def test_packaged_models_load_unchanged_with_the_committed_posteriors(name: str) -> None:
    model = load_default_model(name)
    assert model.feature_set == "paper" and model.features == ("SVO", "RA", "RV", "RD")
    on_disk = json.loads(default_model_path(name).read_text())
    assert "features" not in on_disk
    assert model_to_dict(model) == on_disk  # re-saving writes the same file
    np.testing.assert_allclose(posterior_yield(model, EVIDENCE), COMMITTED[name], rtol=1e-12,
                               atol=0)


def _res_frames(n_cases: int = 10, seed: int = 0) -> pd.DataFrame:
    """Synthetic frames plus a RES column that separates the classes, some of it missing."""
    df = synthetic_frames(n_cases, 21, separation=0.3, seed=seed)
    rng = np.random.default_rng(seed)
    y = (df["label"].astype(str).isin(["1", "yielding"])).to_numpy()
    res = np.where(y, -1.5, 0.5) + rng.normal(0, 0.5, len(df))
    res[::7] = np.nan
    return validate_frames(df.assign(RES=res))


def test_paper_res_fit_save_load_and_pyagrum(tmp_path) -> None:
    df = _res_frames()
    model = fit_model(df, df["label"], feature_set="paper+res")
    assert model.features == ("SVO", "RA", "RV", "RD", "RES") and model.log_ratio.shape[0] == 5
    json_path, _ = save_model(model, tmp_path / "m.json")
    assert json.loads(json_path.read_text())["features"] == "paper+res"
    again = load_model(json_path)
    ev = {**EVIDENCE, "RES": [-2.0, 0.0, np.nan, 1.0, -0.5]}
    np.testing.assert_array_equal(posterior_yield(again, ev), posterior_yield(model, ev))
    np.testing.assert_allclose(PyAgrumPosterior(again).posterior_yield(ev),
                               posterior_yield(model, ev), atol=1e-9)
    # NaN RES contributes nothing: the paper nodes alone
    paper_part = posterior_yield(model, {**EVIDENCE, "RES": [np.nan] * 5})
    from scipy.special import expit

    from socialdrive.intent.posterior import bin_indices
    bins = bin_indices(model, {**EVIDENCE, "RES": [np.nan] * 5})
    assert (bins[:, 4] == -1).all()
    lr = sum(model.log_ratio[j][bins[:, j]] for j in range(4))
    np.testing.assert_allclose(paper_part, expit(model.prior_log_odds + lr))
    with pytest.raises(ValueError, match="missing variable"):
        posterior_yield(model, EVIDENCE)


def test_loco_with_paper_res_runs_and_uses_res() -> None:
    df = _res_frames(8)
    paper = evaluate_frames(df, settings=EvalSettings(k=6))
    res = evaluate_frames(df, settings=EvalSettings(k=6, features="paper+res"))
    acc = {s.method: s.accuracy for s in res.scores}
    base = {s.method: s.accuracy for s in paper.scores}
    assert acc["bn_frame"] > base["bn_frame"] and acc["logreg_frame"] > base["logreg_frame"]
    assert np.isfinite(res.predictions["gnb_frame"]).all()  # NaN RES filled for the baselines


def test_model_file_feature_set_is_checked(tmp_path) -> None:
    data = json.loads(default_model_path("sim").read_text())
    (tmp_path / "bad.json").write_text(json.dumps({**data, "features": "nope"}))
    with pytest.raises(ValueError, match="features: found 'nope'"):
        load_model(tmp_path / "bad.json")
    (tmp_path / "short.json").write_text(json.dumps({**data, "features": "paper+res"}))
    with pytest.raises(ValueError, match="variables.RES: missing key"):
        load_model(tmp_path / "short.json")


def test_cli_features_option(tmp_path) -> None:
    frames = tmp_path / "f.csv"
    _res_frames(6).to_csv(frames, index=False)
    out = tmp_path / "m.json"
    res = runner.invoke(app, ["intent", "fit", "--frames", str(frames), "--features",
                              "paper+res", "--out", str(out), "--k", "5"])
    assert res.exit_code == 0, res.output
    assert load_model(out).feature_set == "paper+res"
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(frames), "--features",
                              "paper+res", "--k", "5"])
    assert res.exit_code == 0 and "Features: paper+res." in res.output
    res = runner.invoke(app, ["intent", "fit", "--frames", str(frames), "--features", "x",
                              "--out", str(tmp_path / "x.json")])
    assert res.exit_code == 2 and "allowed: paper, paper+res" in res.output
    plain = tmp_path / "plain.csv"
    synthetic_frames(4, 11, seed=1).to_csv(plain, index=False)
    res = runner.invoke(app, ["intent", "evaluate", "--frames", str(plain), "--features",
                              "paper+res"])
    assert res.exit_code == 2 and "needs column(s) ['RES']" in res.output


def test_cli_posterior_res(tmp_path) -> None:
    frames = tmp_path / "f.csv"
    _res_frames(6).to_csv(frames, index=False)
    out = tmp_path / "m.json"
    assert runner.invoke(app, ["intent", "fit", "--frames", str(frames), "--features",
                               "paper+res", "--out", str(out), "--k", "5"]).exit_code == 0
    args = ["intent", "posterior", "--model", str(out), "--svo", "45", "--ra", "0", "--rv",
            "0", "--rd", "0"]
    m = load_model(out)
    ev = {"SVO": [45.0], "RA": [0.0], "RV": [0.0], "RD": [0.0]}
    for extra, r in (([], np.nan), (["--res", "-1.5"], -1.5)):
        res = runner.invoke(app, [*args, *extra])
        assert res.exit_code == 0, res.output
        want = float(posterior_yield(m, {**ev, "RES": [r]})[0])
        assert float(res.output.strip().splitlines()[-1]) == pytest.approx(want, abs=1e-6)
    res = runner.invoke(app, ["intent", "posterior", "--model",
                              str(default_model_path("sim")), "--svo", "45", "--ra", "0",
                              "--rv", "0", "--rd", "0", "--res", "1"])
    assert res.exit_code == 2 and "without RES" in res.output
