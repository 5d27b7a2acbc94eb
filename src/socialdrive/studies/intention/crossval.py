"""Leave-one-case-out and cross-domain evaluation of the intention model and baselines.

Splits are always by case (``case_id``), never by frame: the frames of one interaction are
strongly correlated, so a frame-wise split would score the model on near-copies of its
training rows.

Methods (all fitted on the training cases only):

* ``bn_frame``: the paper's network, per frame (eq. 11-14);
* ``bn_filter``: the same network filtered over each case (:mod:`socialdrive.intent.temporal`);
* ``gnb_frame``: Gaussian naive Bayes without discretisation;
* ``gnb_filter``: the same filter applied to the Gaussian naive Bayes likelihood ratios;
* ``logreg_frame``: L2 logistic regression on standardised features;
* ``prior_only``: the training fold's frame share of yielding, for every frame (what a
  classifier scores without looking at the evidence; on imbalanced data its accuracy is the
  majority share, which the others have to beat).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.special import expit

from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, feature_names
from socialdrive.intent.frames_table import lane_change_frames
from socialdrive.intent.model import DEFAULT_K, DEFAULT_P1, DEFAULT_P2, fit_model
from socialdrive.intent.posterior import log_likelihood_ratio
from socialdrive.intent.temporal import (
    DEFAULT_EPS,
    DEFAULT_FORGET,
    DEFAULT_TEMPER,
    filter_log_odds,
)
from socialdrive.studies.intention.baselines import GaussianNaiveBayes, LogisticRegression
from socialdrive.studies.intention.metrics import (
    accuracy,
    brier,
    median_settle_time_s,
    roc_auc,
    settle_time_s,
)

METHODS: dict[str, str] = {
    "bn_frame": "Bayesian network, per frame (paper)",
    "bn_filter": "Bayesian network, filtered",
    "gnb_frame": "Gaussian naive Bayes, per frame",
    "gnb_filter": "Gaussian naive Bayes, filtered",
    "logreg_frame": "Logistic regression (L2), per frame",
    "prior_only": "Training prior only (no evidence)",
}


@dataclass(frozen=True)
class EvalSettings:
    """Model and filter settings of an evaluation run."""

    k: int = DEFAULT_K
    p1: float = DEFAULT_P1
    p2: float = DEFAULT_P2
    temper: float = DEFAULT_TEMPER
    forget: float = DEFAULT_FORGET
    eps: float = DEFAULT_EPS
    #: Use only frames at or before each case's lane-change point (fit and test).
    before_lc: bool = False
    #: The evidence set of every method (socialdrive.features.feature_sets).
    features: str = DEFAULT_FEATURE_SET


@dataclass
class MethodScores:
    """Scores of one method over all test frames and cases."""

    method: str
    accuracy: float
    auc: float
    brier: float
    median_settle_s: float
    n_settled: int
    n_settled_before_lc: int
    n_cases: int


@dataclass
class EvaluationResult:
    """Per-method scores, the per-frame predictions and the per-case settling times."""

    mode: str
    settings: EvalSettings
    scores: list[MethodScores]
    predictions: pd.DataFrame
    settle: pd.DataFrame
    summary: dict[str, int] = field(default_factory=dict)
    #: LOCO: cases not predicted (the only case of their class), as strings.
    skipped_cases: list[str] = field(default_factory=list)


def _filter_by_case(llr: np.ndarray, prior_log_odds: float, cases: np.ndarray,
                    s: EvalSettings) -> np.ndarray:
    out = np.empty_like(llr)
    for c in pd.unique(cases):
        idx = np.flatnonzero(cases == c)
        out[idx] = filter_log_odds(llr[idx], prior_log_odds, s.temper, s.forget, s.eps)
    return out


def predict(train: pd.DataFrame, test: pd.DataFrame, s: EvalSettings) -> dict[str, np.ndarray]:
    """Fit every method on ``train`` and return P(yielding) per ``test`` row.

    Both tables must be validated (:func:`socialdrive.intent.frames_table.validate_frames`),
    so that ``test`` is sorted by case and frame, as the filters need.
    """
    names = list(feature_names(s.features))
    x_tr = train[names].to_numpy(dtype=np.float64)
    x_te = test[names].to_numpy(dtype=np.float64)
    y_tr = train["label"].to_numpy()
    cases = test["case_id"].to_numpy()
    bn = fit_model(train, y_tr, k=s.k, p1=s.p1, p2=s.p2, feature_set=s.features)
    bn_llr = log_likelihood_ratio(bn, x_te)  # NaN evidence: not observed (marginalised)
    if np.isnan(x_tr).any() or np.isnan(x_te).any():  # the baselines need every value:
        fill = np.nanmean(x_tr, axis=0)  # a missing one (RES) is the training mean
        x_tr = np.where(np.isnan(x_tr), fill, x_tr)
        x_te = np.where(np.isnan(x_te), fill, x_te)
    gnb = GaussianNaiveBayes().fit(x_tr, y_tr)
    gnb_llr = gnb.log_likelihood_ratio(x_te)
    lr = LogisticRegression().fit(x_tr, y_tr)
    sig = expit
    return {
        "bn_frame": sig(bn.prior_log_odds + bn_llr),
        "bn_filter": sig(_filter_by_case(bn_llr, bn.prior_log_odds, cases, s)),
        "gnb_frame": sig(gnb.prior_log_odds + gnb_llr),
        "gnb_filter": sig(_filter_by_case(gnb_llr, gnb.prior_log_odds, cases, s)),
        "logreg_frame": lr.predict_proba(x_te),
        "prior_only": np.full(len(test), float(bn.prior[1])),
    }


def loco_predictions(df: pd.DataFrame, s: EvalSettings) -> tuple[pd.DataFrame, list[object]]:
    """Leave-one-case-out predictions: each case is predicted by models fit on all others.

    A case whose removal leaves a single class in training (the only case of its class)
    cannot be predicted; it is skipped and returned in the second element.

    Raises:
        ValueError: fewer than 3 cases, or no case can be predicted.
    """
    cases = pd.unique(df["case_id"])
    if len(cases) < 3:
        raise ValueError(f"leave-one-case-out needs >= 3 cases, got {len(cases)}")
    parts, skipped = [], []
    for c in cases:
        test = df[df["case_id"] == c]
        train = df[df["case_id"] != c]
        if train["label"].nunique() < 2:
            skipped.append(c)
            continue
        pred = predict(train, test, s)
        parts.append(test[["case_id", "frame", "label"]].assign(**pred))
    if not parts:
        raise ValueError("leave-one-case-out: every fold leaves a single class in training")
    out = pd.concat(parts)
    return out.loc[df.index[df.index.isin(out.index)]], skipped


def cross_domain_predictions(train: pd.DataFrame, test: pd.DataFrame,
                             s: EvalSettings) -> pd.DataFrame:
    """Fit on every case of ``train``, predict every frame of ``test``."""
    pred = predict(train, test, s)
    return test[["case_id", "frame", "label"]].assign(**pred)


def score(predictions: pd.DataFrame, test: pd.DataFrame) -> tuple[list[MethodScores],
                                                                    pd.DataFrame]:
    """Per-method scores and the per-case settling-time table of a prediction table."""
    lc = lane_change_frames(test)
    y = predictions["label"].to_numpy()
    settle_rows = []
    scores = []
    for m in METHODS:
        p = predictions[m].to_numpy()
        times = []
        for c, g in predictions.groupby("case_id", sort=False):
            t = settle_time_s(g[m].to_numpy(), int(g["label"].iloc[0]), g["frame"].to_numpy(),
                              float(lc.loc[c]))
            times.append(t)
            settle_rows.append({"method": m, "case_id": c, "label": int(g["label"].iloc[0]),
                                "settle_s": t})
        tt = np.array(times)
        scores.append(MethodScores(m, accuracy(y, p), roc_auc(y, p), brier(y, p),
                                   median_settle_time_s(tt), int(np.isfinite(tt).sum()),
                                   int((tt >= 0).sum()), len(tt)))
    return scores, pd.DataFrame(settle_rows)


def _summary(train: pd.DataFrame, test: pd.DataFrame) -> dict[str, int]:
    def counts(df: pd.DataFrame, tag: str) -> dict[str, int]:
        per_case = df.groupby("case_id")["label"].first()
        return {f"{tag}_cases": int(len(per_case)),
                f"{tag}_yielding_cases": int((per_case == 1).sum()),
                f"{tag}_passing_cases": int((per_case == 0).sum()),
                f"{tag}_frames": int(len(df)),
                f"{tag}_yielding_frames": int((df["label"] == 1).sum()),
                f"{tag}_passing_frames": int((df["label"] == 0).sum())}

    out = counts(train, "train")
    if test is not train:
        out.update(counts(test, "test"))
    return out


def frames_before_lc(df: pd.DataFrame) -> pd.DataFrame:
    """The rows at or before their case's lane-change point (what the AV has seen when it
    must decide).  The labelling rule of the NGSIM cases (who is ahead at completion) is
    nearly visible in RD after the lane change, so this is the stricter test."""
    lc = df["case_id"].map(lane_change_frames(df)).to_numpy()
    # keep the lane-change point as a column: the truncated frame range has another middle
    out = df.assign(lc_frame=lc)
    return out[out["frame"].to_numpy() <= lc].reset_index(drop=True)


def evaluate_frames(frames: pd.DataFrame, test_frames: pd.DataFrame | None = None,
                    settings: EvalSettings | None = None) -> EvaluationResult:
    """Leave-one-case-out on ``frames``, or cross-domain (fit on ``frames``, test on
    ``test_frames``) when a test table is given.  Tables must be validated."""
    s = settings or EvalSettings()
    if s.before_lc:
        frames = frames_before_lc(frames)
        test_frames = frames_before_lc(test_frames) if test_frames is not None else None
    if test_frames is None:
        pred, skipped = loco_predictions(frames, s)
        mode, test = "leave-one-case-out", frames
    else:
        pred, skipped = cross_domain_predictions(frames, test_frames, s), []
        mode, test = "cross-domain", test_frames
    scores, settle = score(pred, test)
    return EvaluationResult(mode, s, scores, pred, settle, _summary(frames, test),
                            [str(c) for c in skipped])
