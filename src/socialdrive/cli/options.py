"""Options shared by several CLI command groups (parsed here once, validated before any work)."""

from __future__ import annotations

import json
from pathlib import Path

from socialdrive.agents.estimators import ESTIMATORS
from socialdrive.intent.default_models import DEFAULT_MODELS
from socialdrive.sim.config import PRESETS
from socialdrive.sim.policies import SCRIPTED_POLICIES
from socialdrive.sim.tv_models import tv_model_names

#: the names the help texts list, from their registries (the presets of `sim.config`, the
#: scripted policies of `sim.policies`, the registered TV driver models of `sim.tv_models`)
PRESETS_LISTED = ", ".join(PRESETS)
POLICIES_LISTED = ", ".join(SCRIPTED_POLICIES)
#: what every --model option takes: a packaged model's name (`intent.default_models`) or a path
MODEL_NAMES = ", ".join(DEFAULT_MODELS)
MODEL_HELP = f"a packaged model ({MODEL_NAMES}) or a model JSON file"
#: what every --estimator option takes (`agents.estimators.load_estimator`)
ESTIMATOR_HELP = (f"{', '.join(ESTIMATORS)}, a packaged model's network ({MODEL_NAMES}), a model "
                  f"JSON file, or module:attribute for your own")


def packaged_or_path(value: Path | None) -> Path | None:
    """A --model value: a packaged model's name (and no such file here) gives its packaged JSON
    file (`intent.default_models.default_model_path`); anything else is a path, as given."""
    if value is None:
        return None
    name = str(value)
    if name in DEFAULT_MODELS and not Path(name).exists():
        from socialdrive.intent.default_models import default_model_path

        return default_model_path(name)
    return value


CONFIG_HELP = ("JSON object of config overrides, e.g. '{\"tv_speed\": [38, 42]}'; the TV "
               f"driver model: '{{\"tv_model\": NAME}}', NAME one of {', '.join(tv_model_names())}")


def env_config_overrides(preset: str | None, config_json: str | None, *,
                         option: str = "--config") -> dict:
    """The env config overrides of `--preset` and `--config`, validated before any work.

    ``option`` is the name the messages give the JSON option (``--sim-config`` for
    ``ngsim followers``).

    Raises:
        ValueError: ``--config`` is not a JSON object, or the config is invalid (the message
            names the option and the key).
    """
    from socialdrive.sim.config import make_config

    try:
        config = json.loads(config_json) if config_json else {}
    except json.JSONDecodeError as exc:
        raise ValueError(f"{option} {config_json!r} is not JSON ({exc}); give a JSON object, "
                         "e.g. '{\"tv_speed\": [38, 42]}'") from exc
    if not isinstance(config, dict):
        raise ValueError(f"{option} must be a JSON object, e.g. '{{\"tv_speed\": [38, 42]}}'")
    if preset:
        config["preset"] = preset
    try:
        make_config(config)
    except ValueError as exc:
        source = f"--preset/{option}" if preset else option
        raise ValueError(f"{source}: {exc}") from exc
    return config
