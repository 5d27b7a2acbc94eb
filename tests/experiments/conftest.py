import pytest

from socialdrive.intent.model import fit_model
from socialdrive.intent.model_io import save_model
from socialdrive.intent.synthetic import synthetic_frames

#: short episodes keep the experiment tests fast (the AV cannot reach the destination)
FAST_ENV = {"duration": 4}


@pytest.fixture(scope="session")
def intent_model_path(tmp_path_factory):
    df = synthetic_frames(n_cases=20, seed=0)
    path = tmp_path_factory.mktemp("model") / "model.json"
    save_model(fit_model(df, df["label"], k=6), path)
    return path
