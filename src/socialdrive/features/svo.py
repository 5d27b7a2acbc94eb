"""Social value orientation (SVO) angle of the target vehicle, paper eq. (1)-(3).

The paper defines the TV's SVO at time t as

    phi_i(t) = arctan(dU_j(t) / dU_i(t))                      (eq. 2)

where dU_i is the change of the TV's longitudinal position between two consecutive samples
and dU_j the mean change of its neighbours (eq. 3).  Here the AV is the TV's only neighbour
(n - 1 = 1), so dU_j is the AV's own displacement.  The angle is limited to [0, 90] degrees:
0 deg = purely individualistic (the TV gains, the AV does not), 45 deg = equal gains,
90 deg = purely altruistic (the AV gains, the TV does not).

Edge cases (the paper's plain arctan of a ratio is undefined there):

* Displacements are clipped at 0 before the angle is taken: a reversing vehicle (negative
  displacement, in practice tracking noise of a stopped car) gains no utility, it does not
  gain "negative" utility that would rotate the angle out of the first quadrant.  With both
  arguments >= 0, ``atan2(d_other, d_self)`` lies in [0, 90] deg by construction, so no
  further clipping of the angle is needed and the result matches the paper's limited ring.
* ``d_self == 0`` (TV stands still) and ``d_other > 0``: 90 deg, the limit of the ratio
  going to +inf (the TV leaves all the gain to the AV).
* ``d_other == 0`` and ``d_self > 0``: 0 deg.
* Both 0 (both stand still, or both reverse): 45 deg.  Nobody gains, so no preference is
  revealed; 45 deg is the value for any equal split (d_self == d_other) and hence the
  continuous extension along the diagonal, and it is the centre of the [0, 90] range, i.e.
  the least informative choice.  ``atan2(0, 0)`` would give 0 deg (fully individualistic),
  which would bias stopped traffic towards "passing".

Non-finite inputs are propagated (NaN in gives NaN out); finite inputs never give NaN,
never warn and never raise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: SVO angle (degrees) assigned when neither vehicle moves forward (0/0).
SVO_BOTH_STILL_DEG = 45.0


def svo_angle(d_self: ArrayLike, d_other: ArrayLike) -> np.ndarray:
    """SVO angle of the TV in degrees, in [0, 90], elementwise (broadcasting).

    Args:
        d_self: change of the TV's longitudinal position between two consecutive samples (m).
        d_other: change of the AV's longitudinal position over the same interval (m).

    Returns:
        ``degrees(atan2(max(d_other, 0), max(d_self, 0)))``, with 45 deg where both clipped
        displacements are 0 (see the module docstring for why).  Always a float ndarray
        (0-d for scalar inputs).
    """
    ds = np.asarray(d_self, dtype=np.float64)
    do = np.asarray(d_other, dtype=np.float64)
    # max(., 0) then + 0.0 turns a -0.0 into +0.0: atan2(+0, -0) would be 180 deg.
    ds_c = np.maximum(ds, 0.0) + 0.0
    do_c = np.maximum(do, 0.0) + 0.0
    with np.errstate(invalid="ignore"):
        phi = np.degrees(np.arctan2(do_c, ds_c))
    both_still = (ds_c == 0.0) & (do_c == 0.0)
    return np.where(both_still, SVO_BOTH_STILL_DEG, phi)
