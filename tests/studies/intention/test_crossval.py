"""Leave-one-case-out and cross-domain evaluation on synthetic frames tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import socialdrive.studies.intention.crossval as ev
from socialdrive.intent.frames_table import lane_change_frames, read_frames, validate_frames
from socialdrive.intent.synthetic import synthetic_frames
from socialdrive.studies.intention.crossval import METHODS, EvalSettings, evaluate_frames
from socialdrive.studies.intention.report import render_markdown


def _table(separation: float, seed: int = 0, n_cases: int = 20) -> pd.DataFrame:
    return validate_frames(synthetic_frames(n_cases, 41, separation, seed=seed))


def _with_evidence(result: ev.EvaluationResult) -> list[ev.MethodScores]:
    return [s for s in result.scores if s.method != "prior_only"]


def test_prior_only_is_loco_anticorrelated_on_balanced_data() -> None:
    # leaving out a case lowers its class's share in the training prior below 0.5
    prior = next(s for s in evaluate_frames(_table(3.0)).scores if s.method == "prior_only")
    assert prior.accuracy == 0.0 and prior.auc == 0.0


def test_separable_classes_score_high() -> None:
    result = evaluate_frames(_table(3.0))
    assert [s.method for s in result.scores] == list(METHODS)
    for s in _with_evidence(result):
        assert s.accuracy > 0.9, s
        assert s.auc > 0.95, s
        assert s.brier < 0.1, s
        assert s.median_settle_s > 0, s  # settled before the lane-change point


def test_inseparable_classes_score_near_chance() -> None:
    result = evaluate_frames(_table(0.0, seed=1, n_cases=30))
    for s in _with_evidence(result):
        assert 0.25 < s.accuracy < 0.7, s
        assert s.auc < 0.7, s


def test_loco_never_trains_on_the_test_case(monkeypatch: pytest.MonkeyPatch) -> None:
    seen = []
    real = ev.predict

    def spy(train: pd.DataFrame, test: pd.DataFrame, s: EvalSettings) -> dict:
        seen.append((set(train["case_id"]), set(test["case_id"])))
        return real(train, test, s)

    monkeypatch.setattr(ev, "predict", spy)
    df = _table(1.0, n_cases=6)
    result = evaluate_frames(df)
    assert len(seen) == 6
    for train_cases, test_cases in seen:
        assert len(test_cases) == 1 and not train_cases & test_cases
        assert len(train_cases) == 5
    # every frame predicted exactly once, in the table's order
    assert result.predictions[["case_id", "frame"]].equals(df[["case_id", "frame"]])


def test_cross_domain_mode() -> None:
    train = _table(3.0, seed=2)
    good = evaluate_frames(train, _table(3.0, seed=3))
    assert good.mode == "cross-domain"
    assert all(s.accuracy > 0.9 for s in _with_evidence(good))
    flipped = _table(3.0, seed=3).assign(label=lambda d: 1 - d["label"])
    bad = evaluate_frames(train, flipped)
    assert all(s.accuracy < 0.1 for s in _with_evidence(bad))
    assert good.summary["test_cases"] == 20


def test_render_markdown_has_every_method() -> None:
    text = render_markdown(evaluate_frames(_table(2.0, n_cases=6)))
    for m in METHODS:
        assert f"`{m}`" in text
    assert "leave-one-case-out" in text


def test_loco_needs_three_cases() -> None:
    with pytest.raises(ValueError, match=">= 3 cases"):
        evaluate_frames(_table(1.0, n_cases=2))


def test_loco_skips_the_only_case_of_a_class() -> None:
    df = _table(1.0, n_cases=8)
    df = df[(df["label"] == 1) | (df["case_id"] == "case001")].reset_index(drop=True)
    result = evaluate_frames(df)
    assert result.skipped_cases == ["case001"]
    assert "case001" not in set(result.predictions["case_id"])
    assert len(result.predictions) == (df["case_id"] != "case001").sum()
    assert all(s.n_cases == 4 for s in result.scores)
    assert np.isnan(result.scores[0].auc)  # only yielding frames left to score
    assert "Skipped cases" in render_markdown(result)


def test_lane_change_frames_default_is_midpoint() -> None:
    df = _table(1.0, n_cases=4)
    given = lane_change_frames(df)
    mid = lane_change_frames(df.drop(columns="lc_frame"))
    np.testing.assert_allclose(given.to_numpy(), mid.to_numpy())


# ---- frames table validation --------------------------------------------------------------

@pytest.mark.parametrize("edit,message", [
    (lambda d: d.drop(columns="RV"), "missing column"),
    (lambda d: d.iloc[:0], "no rows"),
    (lambda d: d.assign(SVO=d["SVO"].astype(object).where(d.index != 3, "x")), "non-numeric"),
    (lambda d: d.assign(RD=d["RD"].where(d.index != 3, np.inf)), "non-finite"),
    (lambda d: d.assign(label="maybe"), "labels must be"),
    (lambda d: d.assign(label=np.where(d.index == 0, 1 - d["label"], d["label"])),
     "changes within case"),
    (lambda d: pd.concat([d, d.iloc[[0]]]), "duplicated"),
])
def test_bad_frames(tmp_path: Path, edit, message: str) -> None:
    p = tmp_path / "frames.csv"
    edit(synthetic_frames(4, 11)).to_csv(p, index=False)
    with pytest.raises(ValueError, match=message) as info:
        read_frames(p)
    assert str(p) in str(info.value)


def test_frames_missing_and_empty_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not found"):
        read_frames(tmp_path / "none.csv")
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValueError, match="cannot read"):
        read_frames(tmp_path / "empty.csv")


def test_text_labels_accepted(tmp_path: Path) -> None:
    df = synthetic_frames(4, 11)
    df["label"] = np.where(df["label"] == 1, "yielding", "Passing")
    p = tmp_path / "f.csv"
    df.sort_values("SVO").to_csv(p, index=False)  # also unsorted rows
    out = read_frames(p)
    assert set(out["label"]) == {0, 1}
    assert out.groupby("case_id")["frame"].apply(lambda f: f.is_monotonic_increasing).all()


def test_before_lc_uses_only_frames_up_to_the_lane_change_point() -> None:
    df = _table(2.0, n_cases=6)
    result = evaluate_frames(df, settings=EvalSettings(before_lc=True))
    lc = lane_change_frames(df)
    pred = result.predictions
    assert (pred["frame"].to_numpy() <= pred["case_id"].map(lc).to_numpy()).all()
    assert len(pred) == 6 * 21  # 41 frames per case, lane-change point in the middle
    assert "up to the lane-change point" in render_markdown(result)


def test_before_lc_keeps_the_lane_change_point_without_lc_column() -> None:
    df = _table(4.0, n_cases=6).drop(columns="lc_frame")  # lc = middle of the full window
    result = evaluate_frames(df, settings=EvalSettings(before_lc=True))
    bn = next(s for s in result.scores if s.method == "bn_frame")
    assert bn.median_settle_s == pytest.approx(2.0)  # settled from the first frame, 20 before


# ---- scores per group of test cases -------------------------------------------------------

def test_scores_by_group(tmp_path: Path) -> None:
    from socialdrive.studies.intention.group_scores import read_case_groups, scores_by_group

    df = _table(2.0, n_cases=6)
    result = evaluate_frames(df)
    ids = sorted(pd.unique(df["case_id"]))
    p = tmp_path / "cases.csv"
    pd.DataFrame({"case_id": ids, "half": [i < 3 for i in range(6)]}).to_csv(p, index=False)
    table = scores_by_group(result.predictions, read_case_groups(p, "half"))
    assert set(table["group"]) == {"True", "False"}
    assert (table.groupby("group")["cases"].first() == 3).all()
    pred = result.predictions
    first = pred[pred["case_id"].isin(ids[:3])]
    row = table[(table["group"] == "True") & (table["method"] == "bn_frame")].iloc[0]
    assert row["frames"] == len(first)
    assert row["accuracy"] == pytest.approx(((first["bn_frame"] > 0.5) == (first["label"] == 1)).mean())
    with pytest.raises(ValueError, match="no column 'nope'"):
        read_case_groups(p, "nope")
    pd.DataFrame({"case_id": ids[:2], "half": [1, 2]}).to_csv(p, index=False)
    with pytest.raises(ValueError, match="no group for case"):
        scores_by_group(result.predictions, read_case_groups(p, "half"))
