"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

# small networks: one thread is fastest, and torch's default (all cores) oversubscribes a
# loaded 2-core machine by an order of magnitude
torch.set_num_threads(1)

REPO_ROOT = Path(__file__).resolve().parents[1]
NGSIM_SAMPLE_NAME = "us101-0750am-0805am-first65535rows.csv.gz"


def ngsim_sample_path() -> Path:
    """The real NGSIM sample: $SOCIALDRIVE_NGSIM (file or folder) or ../shared/data/ngsim/."""
    env = os.environ.get("SOCIALDRIVE_NGSIM")
    base = Path(env) if env else REPO_ROOT.parent / "shared" / "data" / "ngsim"
    return base / NGSIM_SAMPLE_NAME if base.is_dir() else base


@pytest.fixture(scope="session")
def ngsim_sample() -> Path:
    path = ngsim_sample_path()
    if not path.is_file():
        pytest.skip(f"NGSIM sample not found at {path} (set SOCIALDRIVE_NGSIM)")
    return path


@pytest.fixture(scope="session")
def intent_model_path(tmp_path_factory):
    """A small intention model fit on synthetic frames (k = 6), saved once per session."""
    from socialdrive.intent.model import fit_model
    from socialdrive.intent.model_io import save_model
    from socialdrive.intent.synthetic import synthetic_frames

    df = synthetic_frames(n_cases=20, seed=0)
    path = tmp_path_factory.mktemp("model") / "model.json"
    save_model(fit_model(df, df["label"], k=6), path)
    return path
