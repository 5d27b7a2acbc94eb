"""The named evidence sets of the intention model: ``paper`` (the default) and extensions.

* ``paper``: SVO, RA, RV, RD (paper Sec. IV-B), the model of DQN-YI and of every packaged
  model file (a model file without a ``features`` key reads as ``paper``);
* ``paper+res``: the same plus :data:`~socialdrive.features.residual.RES`, the TV's
  deceleration beyond its own car-following (a documented extension, docs/intention-model.md,
  "The extra feature RES").
"""

from __future__ import annotations

from socialdrive.features.interaction import FEATURES
from socialdrive.features.residual import RES

DEFAULT_FEATURE_SET = "paper"
FEATURE_SETS: dict[str, tuple[str, ...]] = {"paper": FEATURES, "paper+res": (*FEATURES, RES)}
#: The features beyond the paper's (their columns are optional in a frames table).
EXTRA_FEATURES: tuple[str, ...] = (RES,)


def feature_names(feature_set: str, option: str = "--features") -> tuple[str, ...]:
    """The evidence names of a feature set; ValueError naming ``option`` and the allowed."""
    if feature_set not in FEATURE_SETS:
        raise ValueError(f"{option} {feature_set!r}: unknown feature set; allowed: "
                         f"{', '.join(FEATURE_SETS)}")
    return FEATURE_SETS[feature_set]


def feature_set_name(names: tuple[str, ...]) -> str:
    """The name of the feature set with exactly these evidence names (in this order)."""
    for name, feats in FEATURE_SETS.items():
        if tuple(names) == feats:
            return name
    raise ValueError(f"no feature set has the features {list(names)}; known: "
                     f"{ {k: list(v) for k, v in FEATURE_SETS.items()} }")
