"""Yielding-intention estimation: SVO and relative features, the Gaussian-discretised
Bayesian network, its evaluation.  The packaged default models: :func:`default_model_path`,
:func:`load_default_model`."""

from socialdrive.intent.default_models import (
    DEFAULT_MODELS,
    default_model_path,
    load_default_model,
)

__all__ = ["DEFAULT_MODELS", "default_model_path", "load_default_model"]
