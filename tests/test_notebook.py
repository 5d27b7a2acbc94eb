"""examples/getting_started.ipynb runs from top to bottom (nbclient, this interpreter's kernel),
and its cells print what they say."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "getting_started.ipynb"


def test_the_example_notebook_runs():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    client.execute()
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                     for o in c.get("outputs", []))
    assert "observation: (11, 4)" in text
    assert "success_rate:" in text
    assert "the same episodes as trusting: True" in text
