"""Record an episode: per-frame vehicle states as CSV and the rendered frames as GIF or MP4."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.atomic import atomic_write
from socialdrive.sim.episodes import EpisodeOutcome, run_episode

VIDEO_SUFFIXES = (".gif", ".mp4")

# headless rendering: no window, no sound device
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


def frames_table(env) -> pd.DataFrame:
    """Every simulation frame of the current episode of `env`: one row per frame, all vehicles."""
    return pd.DataFrame(env.unwrapped.frame_log())


def write_video(frames: list[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write RGB frames as a GIF or MP4 (by the suffix), atomically."""
    import imageio.v2 as imageio

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"video file {path} must end in one of {VIDEO_SUFFIXES}")

    def write(tmp: Path) -> None:
        if path.suffix.lower() == ".gif":
            imageio.mimsave(tmp, frames, format="GIF", duration=1000.0 / fps, loop=0)
        else:
            imageio.mimsave(tmp, frames, format="FFMPEG", fps=fps)

    return atomic_write(path, write)


def record_episode(env, policy, seed: int | None, video: str | Path | None = None,
                   csv: str | Path | None = None) -> EpisodeOutcome:
    """Play one episode, capturing every simulation frame; write the video and the CSV."""
    base = env.unwrapped
    frames: list[np.ndarray] = []
    if video is not None:
        base.frame_callback = lambda: frames.append(base.render())
    try:
        outcome = run_episode(env, policy, seed=seed)
    finally:
        base.frame_callback = None
    if video is not None and frames:
        write_video(frames, video, fps=base.config["simulation_frequency"])
    if csv is not None:
        table = frames_table(env)
        atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
    return outcome
