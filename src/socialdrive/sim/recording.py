"""Record an episode: per-frame vehicle states as CSV and the rendered frames as GIF or MP4."""

from __future__ import annotations

import atexit
import os
import shutil
import stat
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.atomic import atomic_write
from socialdrive.sim.config import DEFAULTS
from socialdrive.sim.constants import LANE_WIDTH
from socialdrive.sim.episode_stats import EpisodeOutcome
from socialdrive.sim.episodes import run_episode

VIDEO_SUFFIXES = (".gif", ".mp4")
#: the rendering keys of the view; `fit_view` leaves a view alone once a user set any of them
VIEW_KEYS = ("screen_width", "screen_height", "scaling", "centering_position")
#: a stream of TVs is drawn this wide (pixels), the whole starting scene in it (`fit_view`)
STREAM_SCREEN_WIDTH = 1600
#: road (m) kept in view beyond the rearmost and the foremost vehicle
VIEW_MARGIN = 10.0


def prepare_rendering(render_mode: str | None = "rgb_array") -> None:
    """Make SDL draw where highway-env can read the pixels back; call before the first render.

    highway-env 1.12.1 draws nothing when ``SDL_VIDEODRIVER=dummy`` (its viewer is disabled),
    so every frame of a recording would be black.  For off-screen rendering
    (``render_mode != "human"``) this sets ``offscreen`` when the variable is ``dummy``, or
    when it is unset and there is no display (``DISPLAY`` / ``WAYLAND_DISPLAY``): SDL then
    does not probe Wayland, which prints "error: XDG_RUNTIME_DIR is invalid ..." on stderr.
    A user's own choice of driver (x11, wayland, offscreen, ...) and on-screen rendering
    (``render_mode="human"``) are left alone.  When ``XDG_RUNTIME_DIR`` is unset or not a
    private folder of this user, SDL's video and audio probes complain about it: it is then
    pointed at a private temporary folder.  Sound is never needed: ``SDL_AUDIODRIVER``
    defaults to ``dummy``.  See docs/scenario.md, "Rendering and recording".
    """
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    if not _valid_runtime_dir(os.environ.get("XDG_RUNTIME_DIR")):
        runtime = tempfile.mkdtemp(prefix="socialdrive-xdg-")  # mode 0700, as SDL wants it
        atexit.register(shutil.rmtree, runtime, ignore_errors=True)
        os.environ["XDG_RUNTIME_DIR"] = runtime
    if render_mode == "human":
        return
    driver = os.environ.get("SDL_VIDEODRIVER")
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if driver == "dummy" or (not driver and not has_display):
        os.environ["SDL_VIDEODRIVER"] = "offscreen"


def _valid_runtime_dir(path: str | None) -> bool:
    """What libwayland accepts: an absolute folder owned by this user, mode 0700."""
    if not path or not os.path.isabs(path):
        return False
    try:
        st = os.stat(path)
    except OSError:
        return False
    return (stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid()
            and stat.S_IMODE(st.st_mode) & 0o077 == 0)


def check_video_path(path: str | Path, option: str = "video file") -> Path:
    """Refuse, before any work, a video path whose suffix or codec is not available."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"{option} {path}: suffix {path.suffix!r} is not a video format; "
                         f"allowed: {list(VIDEO_SUFFIXES)}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError) as exc:
            raise ValueError(f"{option} {path}: writing .mp4 needs ffmpeg through the "
                             f"imageio-ffmpeg package ({exc}); install it or write a .gif") from exc
    return path


def frames_table(env) -> pd.DataFrame:
    """Every simulation frame of the current episode of `env`: one row per frame, all vehicles."""
    return pd.DataFrame(env.unwrapped.frame_log())


#: the legend band under a recorded frame (`with_legend`), pixels
LEGEND_HEIGHT = 24


def with_legend(frames: list[np.ndarray], entries: list[tuple[str, tuple[int, int, int]]],
                caption: str = "") -> list[np.ndarray]:
    """Each frame with a white band of `LEGEND_HEIGHT` pixels below it: a square of each entry's
    colour and its label, left to right, then `caption` (e.g. which TV yields)."""
    from PIL import Image, ImageDraw

    if not frames:
        return frames
    h, w = frames[0].shape[:2]
    band = Image.new("RGB", (w, LEGEND_HEIGHT), (255, 255, 255))
    draw = ImageDraw.Draw(band)
    x = 6
    for label, rgb in entries:
        draw.rectangle([x, 6, x + 11, 17], fill=tuple(int(c) for c in rgb), outline=(0, 0, 0))
        draw.text((x + 16, 6), label, fill=(0, 0, 0))
        x += 16 + int(draw.textlength(label)) + 14
    if caption:
        draw.text((x + 6, 6), caption, fill=(0, 0, 0))
    strip = np.asarray(band, dtype=np.uint8)
    return [np.concatenate([np.asarray(f, dtype=np.uint8)[:, :, :3], strip], axis=0)
            for f in frames]


def write_video(frames: list[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write RGB frames as a GIF or MP4 (by the suffix), atomically."""
    import imageio.v2 as imageio

    path = check_video_path(path)
    if not frames:
        raise ValueError(f"video file {path}: no frame was rendered; nothing was written")

    def write(tmp: Path) -> None:
        if path.suffix.lower() == ".gif":
            imageio.mimsave(tmp, frames, format="GIF", duration=1000.0 / fps, loop=0)
        else:
            # macro_block_size=1: keep the frame size (800 x 200 is not a multiple of 16)
            imageio.mimsave(tmp, frames, format="FFMPEG", fps=fps, codec="libx264",
                            pixelformat="yuv420p", macro_block_size=1)

    return atomic_write(path, write)


def fit_view(base) -> None:
    """Before the first render of the (unwrapped) env `base`: with more than one TV and the
    default view, widen the window to `STREAM_SCREEN_WIDTH` pixels and set its scale (never
    above the default's) and its centre so that every vehicle of the scene as it is now lies in
    it (the stream of the `dense` preset starts up to 550 m behind the AV, past the default
    view's 64 m), and its height to the road and `VIEW_MARGIN` either side of it. The window
    follows the AV, so the stream stays in view while it keeps its place relative to the AV.
    A view a user set (any of `VIEW_KEYS`) is kept as it is."""
    if len(base.tvs) <= 1 or getattr(base, "viewer", None) is not None:
        return
    if any(base.config[key] != DEFAULTS[key] for key in VIEW_KEYS):
        return
    xs = [float(v.position[0]) for v in base.road.vehicles]
    lo, hi = min(xs) - VIEW_MARGIN, max(xs) + VIEW_MARGIN
    scaling = min(float(DEFAULTS["scaling"]), STREAM_SCREEN_WIDTH / (hi - lo))
    across = base.config["lanes_count"] * LANE_WIDTH  # the road's width, m
    height = across + 2 * VIEW_MARGIN
    road_centre = (across - LANE_WIDTH) / 2  # lane 0's centre at y = 0
    x, y = (float(c) for c in base.vehicle.position)
    base.config.update({
        "screen_width": STREAM_SCREEN_WIDTH, "screen_height": int(np.ceil(height * scaling)),
        "scaling": scaling,
        "centering_position": [0.5 + (x - (lo + hi) / 2) * scaling / STREAM_SCREEN_WIDTH,
                               0.5 + (y - road_centre) / height]})


def capture_frame(base, frames: list[np.ndarray]) -> None:
    """Append the rendered image of the (unwrapped) env `base` (the first time, `fit_view`);
    refuse a viewer that draws nothing (highway-env's under SDL's dummy driver): every frame
    would be black."""
    if not frames:
        fit_view(base)
    frames.append(base.render())
    viewer = getattr(base, "viewer", None)
    if len(frames) == 1 and viewer is not None and not getattr(viewer, "enabled", True):
        raise ValueError(
            f"rendering is disabled (SDL_VIDEODRIVER={os.environ.get('SDL_VIDEODRIVER')!r}: "
            "highway-env draws nothing under 'dummy'); the frames would be blank, nothing was "
            "written. Unset it or set SDL_VIDEODRIVER=offscreen")


def record_episode(env, policy, seed: int | None, video: str | Path | None = None,
                   csv: str | Path | None = None) -> EpisodeOutcome:
    """Play one episode, capturing every simulation frame; write the video and the CSV."""
    base = env.unwrapped
    frames: list[np.ndarray] = []
    if video is not None:
        check_video_path(video)
        prepare_rendering(base.render_mode)
        base.frame_callback = lambda: capture_frame(base, frames)
    try:
        outcome = run_episode(env, policy, seed=seed)
    finally:
        base.frame_callback = None
    if video is not None:
        write_video(frames, video, fps=base.config["simulation_frequency"])
    if csv is not None:
        table = frames_table(env)
        atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
    return outcome
