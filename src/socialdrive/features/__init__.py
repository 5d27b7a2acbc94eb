"""The features layer: what the NGSIM pipeline, the intention model and the simulator share.

It imports nothing else of the package (the contract is declared for import-linter in
pyproject.toml).  :mod:`.svo` is the SVO angle (paper eq. 1-3), :mod:`.interaction` the
evidence SVO, RA, RV, RD of one AV-TV interaction, :mod:`.frames` the frame period, the case
window and the columns of the frames table.
"""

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
from socialdrive.features.svo import SVO_BOTH_STILL_DEG, svo_angle

__all__ = [
    "CASE_FRAMES", "CASE_HALF_WINDOW_FRAMES", "EVIDENCE_RANGE", "EVIDENCE_UNITS", "FEATURES",
    "FRAME_COLUMNS", "FRAME_COLUMNS_WITH_LC", "FRAME_DT_S", "LC_COLUMN", "SVO_BOTH_STILL_DEG",
    "interaction_features", "step_features", "svo_angle",
]
