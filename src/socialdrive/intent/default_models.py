"""The packaged intention models (package data in ``socialdrive/data/``).

* ``"sim"``: fit on labelled simulator interactions (`socialdrive intent record`, merge
  policy); the default model of the DQN-YI agent.
* ``"ngsim"``: fit on the cases of the NGSIM US-101 sample.
* ``"interactive_res"``: feature set ``paper+res``, fit on `intent record --preset interactive`
  (batch backend, 1500 episodes, merge policy); the default model of DQN-YI+RES.

How to regenerate them: ``src/socialdrive/data/README.md`` (and docs/intention-model.md, "Packaged default models").
The files are found with :mod:`importlib.resources`, so an editable install and a normal
``pip install .`` (wheel) both work.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from socialdrive.intent.model import IntentModel

#: name -> JSON file name in ``socialdrive/data/`` (the .bifxml has the same stem)
DEFAULT_MODELS: dict[str, str] = {"sim": "intent_sim.json", "ngsim": "intent_ngsim.json",
                                   "interactive_res": "intent_interactive_res.json"}


def default_model_path(name: str = "sim") -> Path:
    """Path of the packaged model JSON ``name`` (a key of :data:`DEFAULT_MODELS`); the .bifxml
    is beside it.

    Raises:
        ValueError: an unknown name (listing the known ones), or the file is missing from
            the installed package.
    """
    if name not in DEFAULT_MODELS:
        raise ValueError(f"unknown default model {name!r}; known: {sorted(DEFAULT_MODELS)}")
    path = Path(str(resources.files("socialdrive") / "data" / DEFAULT_MODELS[name]))
    if not path.is_file():
        raise ValueError(f"default model {name!r}: {path} is missing from the installed "
                         f"package (see socialdrive/data/README.md to regenerate it)")
    return path


def load_default_model(name: str = "sim") -> IntentModel:
    """The packaged model ``name`` (a key of :data:`DEFAULT_MODELS`), loaded and validated.

    Raises:
        ValueError: an unknown name, a missing or invalid file (naming file and key).
    """
    from socialdrive.intent.model_io import load_model

    return load_model(default_model_path(name))
