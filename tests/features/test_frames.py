"""The frame period, the case window and the frames-table columns, written once in
socialdrive.features.frames, against hand-written values and against every writer/reader."""

from __future__ import annotations

import ast
import pathlib

import numpy as np
import pandas as pd
import pytest

import socialdrive
from socialdrive.features import frames as F
from socialdrive.intent.frames_table import validate_frames
from socialdrive.ngsim.cases import CaseRule
from socialdrive.ngsim.frame_features import case_frames

SRC = pathlib.Path(socialdrive.__file__).parent


def test_hand_written_values() -> None:
    assert F.FRAME_DT_S == 0.1
    assert F.CASE_HALF_WINDOW_FRAMES == 30
    assert F.CASE_FRAMES == 61
    assert F.FRAME_COLUMNS == ("case_id", "frame", "label", "SVO", "RA", "RV", "RD")
    assert F.FRAME_COLUMNS_WITH_LC == (*F.FRAME_COLUMNS, "lc_frame")
    assert F.LC_COLUMN == "lc_frame"


def test_the_ngsim_case_rule_uses_the_window() -> None:
    rule = CaseRule()
    assert rule.half_window_frames == F.CASE_HALF_WINDOW_FRAMES
    assert rule.horizon_s == pytest.approx(6.0)


def test_the_empty_ngsim_frames_table_has_the_schema() -> None:
    empty = pd.DataFrame(columns=["ego_store_row", "tv_store_row", "start_frame", "end_frame",
                                  "case_id", "label"])
    store = {k: np.array([]) for k in ("frame", "y", "v", "a")}
    assert tuple(case_frames(store, empty).columns) == F.FRAME_COLUMNS


@pytest.mark.parametrize("missing", F.FRAME_COLUMNS)
def test_the_reader_requires_every_schema_column(missing: str) -> None:
    row = {"case_id": 1, "frame": 0, "label": "yielding", "SVO": 45.0, "RA": 0.0, "RV": 0.0,
           "RD": 1.0}
    validate_frames(pd.DataFrame([row]))
    with pytest.raises(ValueError, match=f"missing column.*'{missing}'"):
        validate_frames(pd.DataFrame([{k: v for k, v in row.items() if k != missing}]))


def _assigned_names(tree: ast.AST) -> set[str]:
    out = set()
    for node in ast.walk(tree):
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        out |= {t.id for t in targets if isinstance(t, ast.Name)}
    return out


@pytest.mark.parametrize("name", ["FRAME_DT_S", "FRAME_COLUMNS", "HALF_WINDOW", "LC_COLUMN",
                                  "CASE_HALF_WINDOW_FRAMES", "SVO_BOTH_STILL_DEG", "FEATURES"])
def test_each_concept_is_assigned_once_in_the_package(name: str) -> None:
    where = [p.relative_to(SRC).as_posix() for p in sorted(SRC.rglob("*.py"))
             if name in _assigned_names(ast.parse(p.read_text(encoding="utf-8")))]
    assert len(where) <= 1 and all(w.startswith("features/") for w in where), where
