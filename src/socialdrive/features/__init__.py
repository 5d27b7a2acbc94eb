"""The features layer: what the NGSIM pipeline, the intention model and the simulator share.

It imports nothing else of the package but :mod:`socialdrive.text` (the contract is declared
for import-linter in pyproject.toml).  :mod:`.evidence` is the type of an evidence feature
(:class:`EvidenceFeature`) and the one registry of them, :mod:`.registry` the built-in entries
and the lists derived from them; :mod:`.svo` is the SVO angle (paper eq. 1-3), :mod:`.paper`
the paper's evidence SVO, RA, RV, RD, :mod:`.residual` the extension RES (the TV's deceleration
beyond its own car-following), :mod:`.interaction` the paper's evidence over a trajectory and
per step, :mod:`.frames` the frame period, the case window and the columns of the frames table,
and :mod:`.feature_sets` the named evidence sets.
"""

from socialdrive.features.evidence import (
    EvidenceFeature,
    get_feature,
    register,
    registered_names,
    step_values,
    trajectory_values,
    unregister,
)
from socialdrive.features.feature_sets import (
    DEFAULT_FEATURE_SET,
    EXTRA_FEATURES,
    FEATURE_SETS,
    feature_names,
    feature_set_name,
)
from socialdrive.features.frames import (
    CASE_FRAMES,
    CASE_HALF_WINDOW_FRAMES,
    FRAME_COLUMNS,
    FRAME_COLUMNS_WITH_LC,
    FRAME_DT_S,
    LC_COLUMN,
)
from socialdrive.features.interaction import (
    EVIDENCE_RANGE,
    EVIDENCE_UNITS,
    FEATURES,
    interaction_features,
    step_features,
)
from socialdrive.features.registry import BUILTIN_FEATURES
from socialdrive.features.residual import RES, lane_leader, residual_acceleration
from socialdrive.features.svo import SVO_BOTH_STILL_DEG, svo_angle

__all__ = [
    "BUILTIN_FEATURES", "EvidenceFeature", "get_feature", "register", "registered_names",
    "step_values", "trajectory_values", "unregister",
    "DEFAULT_FEATURE_SET", "EXTRA_FEATURES", "FEATURE_SETS", "RES", "feature_names",
    "feature_set_name", "lane_leader", "residual_acceleration",
    "CASE_FRAMES", "CASE_HALF_WINDOW_FRAMES", "EVIDENCE_RANGE", "EVIDENCE_UNITS", "FEATURES",
    "FRAME_COLUMNS", "FRAME_COLUMNS_WITH_LC", "FRAME_DT_S", "LC_COLUMN", "SVO_BOTH_STILL_DEG",
    "interaction_features", "step_features", "svo_angle",
]
