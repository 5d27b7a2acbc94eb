"""The registered evidence features: the built-in ones, and the lists derived from them.

A feature is one :class:`~socialdrive.features.evidence.EvidenceFeature` object (in its own
module) and one entry of :data:`BUILTIN_FEATURES` below; every list of features in the package
(the paper's :data:`FEATURES`, :data:`EVIDENCE_RANGE`, :data:`EVIDENCE_UNITS`, the feature sets,
the frames table's columns, the CLI's help texts, the methods' observations) is derived from the
registry.  A feature registered at run time (:func:`~socialdrive.features.evidence.register`)
joins them the same way (docs/intention-model.md, "Adding an evidence feature").
"""

from __future__ import annotations

from socialdrive.features.evidence import (
    EVIDENCE_RANGE,
    EVIDENCE_UNITS,
    FEATURE_SETS,
    EvidenceFeature,
    paper_features,
    register,
)
from socialdrive.features.paper import RA, RD, RV, SVO
from socialdrive.features.residual import RES_FEATURE

#: The built-in features, in the order of every feature set: the paper's four (Sec. IV-B),
#: then the extension RES (:mod:`socialdrive.features.residual`).
BUILTIN_FEATURES: tuple[EvidenceFeature, ...] = (SVO, RA, RV, RD, RES_FEATURE)

for _feature in BUILTIN_FEATURES:
    register(_feature, replace=True)

#: Names of the paper's evidence variables, in the order used throughout the package.
FEATURES: tuple[str, ...] = paper_features()

__all__ = ["BUILTIN_FEATURES", "EVIDENCE_RANGE", "EVIDENCE_UNITS", "FEATURES", "FEATURE_SETS"]
