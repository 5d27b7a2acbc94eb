"""Model file contract: JSON (authoritative) plus a pyAgrum .bifxml beside it.

JSON layout::

    {
      "format": "socialdrive-intent-model", "version": 1,
      "prior": {"yielding": p, "passing": q},
      "k": 10, "p1": 0.01, "p2": 0.99,
      "variables": {
        "SVO": {"edges": [k+1 increasing numbers],
                "gaussian": {"yielding": {"mu": m, "sigma": s}, "passing": {...}},
                "cpt": {"yielding": [k probabilities], "passing": [k probabilities]}},
        "RA": {...}, "RV": {...}, "RD": {...}
      }
    }

Optional: ``"features": "paper+res"`` (a feature set of :mod:`socialdrive.features.feature_sets`;
then ``variables`` holds its nodes, e.g. also ``RES``).  It is written only for a set other than
the paper's, and a file without it reads as ``"paper"``: every model file written before the key
existed stays valid and loads unchanged.

The CPT is what inference uses; the Gaussians are kept for reference and plotting.  The
.bifxml (same stem) is the same network for pyAgrum (``gum.loadBN``); pyAgrum writes its
tables with 6 significant digits, so the JSON is the exact copy and the one that is loaded.

Both files are written atomically (temporary file in the same folder, then ``os.replace``).
Loading validates everything (``format`` and ``version`` first: exactly the two above) and
raises ValueError naming the file, the key, the value found and what is allowed.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyagrum as gum

from socialdrive.atomic import atomic_write
from socialdrive.features.feature_sets import DEFAULT_FEATURE_SET, FEATURE_SETS
from socialdrive.intent.bayesnet import to_bayesnet
from socialdrive.intent.discretise import MAX_K, Gaussian
from socialdrive.intent.input_files import existing_file
from socialdrive.intent.labels import CLASSES
from socialdrive.intent.model import IntentModel, VariableModel

FORMAT = "socialdrive-intent-model"
VERSION = 1
#: Tolerance on "sums to 1" for the prior and each CPT row.
SUM_TOL = 1e-6


def model_to_dict(model: IntentModel) -> dict[str, Any]:
    """The JSON-ready dict of the model (floats kept at full precision)."""
    features = ({} if model.feature_set == DEFAULT_FEATURE_SET
                else {"features": model.feature_set})
    return {
        "format": FORMAT,
        "version": VERSION,
        **features,
        "prior": {c: float(model.prior[i]) for i, c in enumerate(CLASSES)},
        "k": int(model.k),
        "p1": float(model.p1),
        "p2": float(model.p2),
        "variables": {
            name: {
                "edges": [float(e) for e in v.edges],
                "gaussian": {c: {"mu": v.gaussian[c].mu, "sigma": v.gaussian[c].sigma}
                             for c in CLASSES},
                "cpt": {c: [float(p) for p in v.cpt[i]] for i, c in enumerate(CLASSES)},
            }
            for name, v in model.variables.items()
        },
    }


def bifxml_path(json_path: str | os.PathLike[str]) -> Path:
    """The .bifxml written beside a model JSON (same stem)."""
    return Path(json_path).with_suffix(".bifxml")


def save_model(model: IntentModel, path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``path`` (JSON) and ``path`` with suffix .bifxml, atomically. Returns both."""
    json_path = Path(path)
    if json_path.suffix.lower() == ".bifxml":
        raise ValueError(f"{json_path}: the model path is the JSON file, not the .bifxml")
    bif = bifxml_path(json_path)
    text = json.dumps(model_to_dict(model), indent=2) + "\n"
    atomic_write(bif, lambda tmp: gum.saveBN(to_bayesnet(model), str(tmp)))
    atomic_write(json_path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return json_path, bif


class _Checker:
    """Validation helpers that name the file and the key path in every error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, msg: str) -> ValueError:
        return ValueError(f"{self.source}: {key}: {msg}")

    def get(self, obj: Any, name: str, key: str) -> Any:
        if not isinstance(obj, dict):
            raise self.fail(key, f"expected an object, got {type(obj).__name__}")
        if name not in obj:
            full = f"{key}.{name}" if key else name
            raise self.fail(full, "missing key")
        return obj[name]

    def number(self, x: Any, key: str) -> float:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise self.fail(key, f"expected a finite number, got {x!r}")
        return float(x)

    def vector(self, x: Any, n: int, key: str) -> np.ndarray:
        if not isinstance(x, list):
            raise self.fail(key, f"expected a list of {n} numbers, got {type(x).__name__}")
        if len(x) != n:
            raise self.fail(key, f"expected {n} numbers, got {len(x)}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(x)])

    def distribution(self, x: np.ndarray, key: str) -> np.ndarray:
        if (x <= 0).any():
            raise self.fail(key, "probabilities must be > 0 (a 0 lets one node veto the rest)")
        if abs(x.sum() - 1.0) > SUM_TOL:
            raise self.fail(key, f"probabilities must sum to 1, sum is {x.sum():.9g}")
        return x


def model_from_dict(data: Any, source: str = "<model>") -> IntentModel:
    """Validate a parsed model file and build the model.

    Raises:
        ValueError: ``"<source>: <key>: <problem>"`` for the first problem found.
    """
    ck = _Checker(source)
    if not isinstance(data, dict):
        raise ck.fail("<top>", f"expected a JSON object, got {type(data).__name__}")
    fmt = ck.get(data, "format", "")
    if fmt != FORMAT:
        raise ck.fail("format", f"found {fmt!r}, expected {FORMAT!r} (not a socialdrive "
                                f"intention model file)")
    version = ck.get(data, "version", "")
    if isinstance(version, bool) or version != VERSION:
        raise ck.fail("version", f"found {version!r}, expected {VERSION} (the model file "
                                 f"version this socialdrive reads)")
    feature_set = data.get("features", DEFAULT_FEATURE_SET)
    if not isinstance(feature_set, str) or feature_set not in FEATURE_SETS:
        raise ck.fail("features", f"found {feature_set!r}, expected one of "
                                  f"{list(FEATURE_SETS)} (absent: {DEFAULT_FEATURE_SET!r})")
    names = FEATURE_SETS[feature_set]
    prior_obj = ck.get(data, "prior", "")
    prior = np.array([ck.number(ck.get(prior_obj, c, "prior"), f"prior.{c}") for c in CLASSES])
    ck.distribution(prior, "prior")
    k_raw = ck.get(data, "k", "")
    if isinstance(k_raw, bool) or not isinstance(k_raw, int) or not 1 <= k_raw <= MAX_K:
        raise ck.fail("k", f"expected an integer in 1..{MAX_K}, got {k_raw!r}")
    p1 = ck.number(ck.get(data, "p1", ""), "p1")
    p2 = ck.number(ck.get(data, "p2", ""), "p2")
    if not 0.0 < p1 < p2 < 1.0:
        raise ck.fail("p1/p2", f"need 0 < p1 < p2 < 1, got p1={p1}, p2={p2}")
    variables_obj = ck.get(data, "variables", "")
    variables: dict[str, VariableModel] = {}
    for name in names:
        key = f"variables.{name}"
        var = ck.get(variables_obj, name, "variables")
        edges = ck.vector(ck.get(var, "edges", key), k_raw + 1, f"{key}.edges")
        steps = np.diff(edges)
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0))
            raise ck.fail(f"{key}.edges", f"edges must be strictly increasing "
                          f"(edge {i + 1} = {float(edges[i + 1])!r} <= edge {i} = "
                          f"{float(edges[i])!r})")
        g_obj = ck.get(var, "gaussian", key)
        gaussians = {}
        for c in CLASSES:
            gk = f"{key}.gaussian.{c}"
            gc = ck.get(g_obj, c, f"{key}.gaussian")
            mu = ck.number(ck.get(gc, "mu", gk), f"{gk}.mu")
            sigma = ck.number(ck.get(gc, "sigma", gk), f"{gk}.sigma")
            if sigma <= 0:
                raise ck.fail(f"{gk}.sigma", f"must be > 0, got {sigma!r}")
            gaussians[c] = Gaussian(mu, sigma)
        cpt_obj = ck.get(var, "cpt", key)
        rows = []
        for c in CLASSES:
            ckey = f"{key}.cpt.{c}"
            row = ck.vector(ck.get(cpt_obj, c, f"{key}.cpt"), k_raw, ckey)
            rows.append(ck.distribution(row, ckey))
        variables[name] = VariableModel(name, edges, gaussians, np.stack(rows))
    return IntentModel(prior, k_raw, p1, p2, variables, names)


def load_model(path: str | os.PathLike[str]) -> IntentModel:
    """Read and validate a model JSON.

    Raises:
        ValueError: missing file, unreadable or corrupt JSON, or any invalid key (the
            message names the file and the key).
    """
    p = existing_file(path, "model")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: corrupt JSON: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read model file: {exc}") from exc
    return model_from_dict(data, str(p))


def load_bayesnet(path: str | os.PathLike[str]) -> gum.BayesNet:
    """Load the .bifxml beside a model JSON (or a .bifxml path) with ``gum.loadBN``."""
    p = Path(path)
    bif = p if p.suffix.lower() == ".bifxml" else bifxml_path(p)
    existing_file(bif, "bifxml")
    try:
        return gum.loadBN(str(bif))
    except Exception as exc:  # pyAgrum raises its own exception types
        raise ValueError(f"{bif}: cannot load as a pyAgrum network: {exc}") from exc
