"""Options shared by several CLI command groups (parsed here once, validated before any work)."""

from __future__ import annotations

import json


def env_config_overrides(preset: str | None, config_json: str | None) -> dict:
    """The env config overrides of `--preset` and `--config`, validated before any work.

    Raises:
        ValueError: ``--config`` is not a JSON object, or the config is invalid (the message
            names the option and the key).
    """
    from socialdrive.sim.config import make_config

    try:
        config = json.loads(config_json) if config_json else {}
    except json.JSONDecodeError as exc:
        raise ValueError(f"--config {config_json!r} is not JSON ({exc}); give a JSON object, "
                         "e.g. '{\"tv_speed\": [38, 42]}'") from exc
    if not isinstance(config, dict):
        raise ValueError("--config must be a JSON object, e.g. '{\"tv_speed\": [38, 42]}'")
    if preset:
        config["preset"] = preset
    try:
        make_config(config)
    except ValueError as exc:
        source = "--preset/--config" if preset else "--config"
        raise ValueError(f"{source}: {exc}") from exc
    return config
