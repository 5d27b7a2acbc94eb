"""The named evidence sets of the intention model, derived from the feature registry.

* ``paper``: SVO, RA, RV, RD (paper Sec. IV-B), the model of DQN-YI and of every packaged
  model file (a model file without a ``features`` key reads as ``paper``);
* ``paper+<x>`` for every registered feature X beyond the paper's: the same plus X; the
  built-in one is ``paper+res`` (:data:`~socialdrive.features.residual.RES`, the TV's
  deceleration beyond its own car-following; docs/intention-model.md, "The extra feature RES").
"""

from __future__ import annotations

from socialdrive.features.evidence import (
    DEFAULT_FEATURE_SET,
    FEATURE_SETS,
    extra_features,
    feature_names,
    feature_set_name,
    feature_sets,
    feature_sets_help,
)
from socialdrive.features.registry import BUILTIN_FEATURES

#: The built-in features beyond the paper's (their columns are optional in a frames table;
#: `extra_features()` also lists one registered later).
EXTRA_FEATURES: tuple[str, ...] = tuple(f.name for f in BUILTIN_FEATURES if not f.paper)

__all__ = ["DEFAULT_FEATURE_SET", "EXTRA_FEATURES", "FEATURE_SETS", "extra_features",
           "feature_names", "feature_set_name", "feature_sets", "feature_sets_help"]
