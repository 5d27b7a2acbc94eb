"""Yielding-intention estimation: the Gaussian-discretised Bayesian network over the evidence
SVO, RA, RV, RD, its evaluation.  The packaged default models: :func:`default_model_path`,
:func:`load_default_model`.  The SVO angle and the evidence are defined in the features layer
(:mod:`socialdrive.features`) and re-exported here: :func:`svo_angle`,
:func:`interaction_features`, :func:`step_features`, :data:`FEATURES`."""

from socialdrive.features import FEATURES, interaction_features, step_features, svo_angle
from socialdrive.intent.default_models import (
    DEFAULT_MODELS,
    default_model_path,
    load_default_model,
)

__all__ = ["DEFAULT_MODELS", "FEATURES", "default_model_path", "interaction_features",
           "load_default_model", "step_features", "svo_angle"]
