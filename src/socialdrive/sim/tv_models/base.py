"""What a TV driver model perceives (`TVInputs`) and what it is (`TVDriverModel`).

Both backends gather the same inputs, once per frame: the highway-env backend for one TV
(floats), the batch backend for the k TVs of N envs at once (arrays (N, k)); then they call
`model.acceleration(inputs)` and clip the result to the vehicle's authority, +-ACC_MAX.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from socialdrive.sim.tv_model import Scalar, TVParams


@dataclass(frozen=True)
class TVInputs:
    """One frame's percept of the TVs: floats for one TV, arrays (N, k) for k TVs in N envs.

    The social percept (`need`, `dx`, `dv`, `av_was_leader`) is the TV's delayed one, as it
    perceived the AV `params.reaction_time` ago (need 0, `av_was_leader` False until it has
    perceived anything); `a_idm`, `av_is_leader` and `speed` are the current frame's.
    """

    #: the TVs' driver parameters: the sampled intention, SVO and reaction time, the ``tv_*`` keys
    params: TVParams
    #: m/s^2, IDM acceleration toward the TV's current own-lane leader (the AV once in its lane)
    a_idm: Scalar
    #: merge pressure in [0, 1] (`tv_model.merge_pressure`): how strongly the TV perceives the
    #: AV's wish to enter its lane (its lateral offset and speed toward it, or its being stuck)
    need: Scalar
    #: m, x_AV - x_TV (centres)
    dx: Scalar
    #: m/s, v_AV - v_TV along the road
    dv: Scalar
    #: the AV is the TV's own-lane leader now (bool or bool array)
    av_is_leader: Any
    #: the AV was its own-lane leader as perceived `params.reaction_time` ago
    av_was_leader: Any
    #: m/s, the TV's speed now
    speed: Scalar
    #: m, the vehicles' length (bumper-to-bumper gaps from centre distances)
    vehicle_length: float
    #: free-road IDM (no leader) of every TV, evaluated when called (an extra IDM evaluation
    #: that a model pays only when it needs it)
    free_road_idm: Callable[[], Scalar]


@runtime_checkable
class TVDriverModel(Protocol):
    """A TV driver model: built once from the config, then one acceleration per frame.

    `acceleration` must be a pure function of its inputs (no state kept between frames: the
    perception delay is the backends' and arrives in `TVInputs`), written over numpy arrays so
    that the same code serves one TV (floats) and N x k TVs (arrays).
    """

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> TVDriverModel:
        """The model for a validated config (`socialdrive.sim.config.make_config`)."""
        ...

    def acceleration(self, inputs: TVInputs) -> np.ndarray:
        """m/s^2, the TVs' longitudinal acceleration (the shape of `inputs.a_idm`), before the
        vehicle's clip to +-ACC_MAX."""
        ...
