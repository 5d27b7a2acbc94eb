"""TV driver models: the protocol, the registry and the built-in models.

A TV driver model turns what a target vehicle perceives (`TVInputs`, arrays over N envs and k
TVs, or floats for one TV) into its longitudinal acceleration, as one pure numpy function that
both backends call (`TVDriverModel`).  The config key ``tv_model`` names the model; the
registry (`register_tv_model`, `tv_model_names`) maps each key to its class.  Built in:
``svo``, the paper's SVO utility (`socialdrive.sim.tv_models.svo`).  See docs/tv-models.md,
"Adding a TV driver model".
"""

from socialdrive.sim.tv_models.base import TVDriverModel, TVInputs
from socialdrive.sim.tv_models.registry import (
    DEFAULT_TV_MODEL,
    check_tv_model,
    make_tv_model,
    register_tv_model,
    tv_model_class,
    tv_model_names,
    unregister_tv_model,
)
from socialdrive.sim.tv_models.svo import SVOModel

__all__ = [
    "DEFAULT_TV_MODEL", "SVOModel", "TVDriverModel", "TVInputs", "check_tv_model",
    "make_tv_model", "register_tv_model", "tv_model_class", "tv_model_names",
    "unregister_tv_model",
]
