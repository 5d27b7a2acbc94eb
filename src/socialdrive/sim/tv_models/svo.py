"""``svo``: the paper's SVO utility, the default TV driver model.

The TV maximises cos(phi) U_self + sin(phi) U_other (`socialdrive.sim.tv_model`, eq. (1) of
the paper): IDM toward its own leader, bent toward the gap the merging AV needs as much as its
SVO phi and the perceived merge pressure ask.  Its parameters are the ``tv_*`` keys read into
`TVParams`, among them the passer options: ``tv_passer_delayed_leader`` (a passing TV follows a
cut-in AV only `reaction_time` late, `tv_model.passer_idm`), ``tv_passer_max_decel`` (a passing
TV's braking bound, `tv_model.passer_braking_bound`) and ``tv_max_decel`` (every TV's).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from socialdrive.sim import tv_model
from socialdrive.sim.tv_models.base import TVInputs
from socialdrive.sim.tv_models.registry import register_tv_model


@register_tv_model("svo")
class SVOModel:
    """The SVO compromise between the TV's IDM wish and the AV's need, with the passer options."""

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> SVOModel:
        return cls()

    def acceleration(self, inputs: TVInputs) -> np.ndarray:
        p, a_idm = inputs.params, inputs.a_idm
        if p.passer_delayed_leader and np.any(inputs.av_is_leader):
            a_idm = tv_model.passer_idm(a_idm, inputs.free_road_idm(), inputs.av_is_leader,
                                        inputs.av_was_leader, p.intention, True)
        return tv_model.tv_acceleration(p, a_idm, inputs.need, inputs.dx, inputs.dv,
                                        inputs.vehicle_length)
