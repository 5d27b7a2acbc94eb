"""Recorded videos: one frame per simulation frame, and never blank.

highway-env 1.12.1 switches its drawing off under ``SDL_VIDEODRIVER=dummy``; importing
`socialdrive.sim.recording` used to set exactly that, so every GIF was one black frame.
The references are highway-env's own colours (its road grey, its ego-vehicle green) and the
episode's frame log, not the recording code.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest
from highway_env.road.graphics import WorldSurface
from highway_env.vehicle.graphics import VehicleGraphics

import socialdrive  # noqa: F401  (registers the environment)
from socialdrive.sim.constants import ENV_ID
from socialdrive.sim.highway.policies import make_policy

SHORT = 3.0  # s of episode: 31 simulation frames at 10 Hz, the lane change has begun by then


@pytest.fixture
def recording(monkeypatch):
    """`socialdrive.sim.recording`, (re)imported the way a fresh process imports it: with no
    SDL driver chosen by the user (the trigger of the blank GIFs)."""
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    import socialdrive.sim.recording as module

    return importlib.reload(module)


def _frames_with(video: np.ndarray, rgb: tuple[int, int, int], tol: int) -> np.ndarray:
    """Per frame: does some pixel have the colour `rgb` (each channel within `tol`)?"""
    near = np.ones(video.shape[:-1], dtype=bool)
    for c in range(3):
        near &= np.abs(video[..., c].astype(np.int16) - rgb[c]) <= tol
    return near.any(axis=(1, 2))


def _assert_drawn(video: np.ndarray, n_frames: int, shape=(200, 800), tol: int = 0) -> None:
    """`n_frames` frames of `shape`, each with highway-env's road and its green AV drawn."""
    assert video.shape == (n_frames, *shape, 3)
    flat = video.reshape(n_frames, -1)
    std = flat.std(axis=1, dtype=np.float32)
    assert (std > 10.0).all(), f"blank frames: {np.flatnonzero(std <= 10.0).tolist()}"
    for name, rgb in (("road", WorldSurface.GREY), ("AV", VehicleGraphics.EGO_COLOR)):
        drawn = _frames_with(video, rgb, tol)
        assert drawn.all(), f"no {name} {rgb} in frames {np.flatnonzero(~drawn).tolist()}"
    moved = np.abs(video[-1].astype(np.int16) - video[0]).mean()
    assert moved > 0.5, "the scene does not change over the episode"


@pytest.mark.parametrize("preset", ["paper-case-1", "paper-case-2"])
@pytest.mark.parametrize("driver", [None, "dummy"])
def test_gif_has_one_drawn_frame_per_simulation_frame(recording, monkeypatch, tmp_path,
                                                      preset, driver):
    if driver is not None:  # the user's own headless setting, as highway-env's docs suggest
        monkeypatch.setenv("SDL_VIDEODRIVER", driver)
    env = gym.make(ENV_ID, config={"preset": preset, "duration": SHORT}, render_mode="rgb_array")
    gif, csv = tmp_path / "run.gif", tmp_path / "run.csv"
    try:
        recording.record_episode(env, make_policy("merge"), seed=0, video=gif, csv=csv)
        n_frames = len(env.unwrapped.frame_log())
    finally:
        env.close()
    assert n_frames == int(SHORT * 10) + 1  # the reset's frame and one per 0.1 s
    assert len(pd.read_csv(csv)) == n_frames
    _assert_drawn(iio.imread(gif, index=None), n_frames)


def test_mp4_has_one_drawn_frame_per_simulation_frame(recording, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    env = gym.make(ENV_ID, config={"preset": "paper-case-1", "duration": SHORT},
                   render_mode="rgb_array")
    mp4 = tmp_path / "run.mp4"
    try:
        recording.record_episode(env, make_policy("merge"), seed=0, video=mp4)
        n_frames = len(env.unwrapped.frame_log())
    finally:
        env.close()
    video = _read_ffmpeg(mp4)
    assert video.shape == (n_frames, 200, 800, 3)  # no resize to a multiple of 16
    _assert_drawn(video, n_frames, tol=24)  # lossy codec: near colours, not equal


def _read_ffmpeg(path) -> np.ndarray:
    import imageio.v2 as imageio

    reader = imageio.get_reader(path, format="FFMPEG")
    try:
        return np.stack(list(reader.iter_data()))  # its len() is inf
    finally:
        reader.close()


def test_mp4_without_ffmpeg_is_refused_before_any_work(recording, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails: not installed
    env = gym.make(ENV_ID, config={"preset": "paper-case-1", "duration": SHORT},
                   render_mode="rgb_array")
    ran = []
    with pytest.raises(ValueError, match=r"run\.mp4.*imageio-ffmpeg.*\.gif"):
        recording.record_episode(env, lambda base, obs: ran.append(1) or 1, seed=0,
                                 video=tmp_path / "run.mp4", csv=tmp_path / "run.csv")
    env.close()
    assert not ran and list(tmp_path.iterdir()) == []


def test_rendering_leaves_a_users_display_alone(recording, monkeypatch):
    """On-screen rendering (render_mode="human") and a user's real display keep SDL's own
    choice; only the headless cases get `offscreen`."""
    monkeypatch.setenv("DISPLAY", ":0")
    recording.prepare_rendering("rgb_array")
    assert "SDL_VIDEODRIVER" not in os.environ
    recording.prepare_rendering("human")
    assert "SDL_VIDEODRIVER" not in os.environ
    monkeypatch.setenv("SDL_VIDEODRIVER", "x11")
    recording.prepare_rendering("rgb_array")
    assert os.environ["SDL_VIDEODRIVER"] == "x11"
    monkeypatch.delenv("DISPLAY")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    recording.prepare_rendering("human")
    assert os.environ["SDL_VIDEODRIVER"] == "dummy"
    recording.prepare_rendering("rgb_array")
    assert os.environ["SDL_VIDEODRIVER"] == "offscreen"


_CASE_SCRIPT = textwrap.dedent("""
    import numpy as np
    from socialdrive.studies.learners.case_studies import run_case

    class Slower:  # a stand-in agent: always "SLOWER", it stays clear of the FV
        def act(self, obs, deterministic=True):
            return np.array([4])

    case = run_case(Slower(), "DQN", "paper-case-1", video={gif!r})
    print(len(case["frames"]))
""")


def test_case_video_is_drawn_and_sdl_prints_no_error(tmp_path):
    """`reproduce`'s case studies in a fresh process, headless: SDL used to probe Wayland
    there and print "error: XDG_RUNTIME_DIR is invalid or not set" on stderr."""
    gif = tmp_path / "case1.gif"
    env = {k: v for k, v in os.environ.items()
           if k not in ("SDL_VIDEODRIVER", "XDG_RUNTIME_DIR", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"
    r = subprocess.run([sys.executable, "-c", _CASE_SCRIPT.format(gif=str(gif))], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "error" not in r.stderr.lower() and "XDG_RUNTIME_DIR" not in r.stderr, r.stderr
    from socialdrive.sim.recording import LEGEND_HEIGHT

    video = iio.imread(gif, index=None)
    assert video.shape[1] == 200 + LEGEND_HEIGHT  # the case GIF's legend band below the scene
    # the scene above the band drawn (the band's own green square must not count as the AV)
    _assert_drawn(np.ascontiguousarray(video[:, :200]), int(r.stdout.split()[-1]))


def test_the_legend_band_is_added_below_each_frame_with_each_entrys_colour():
    """with_legend: the frame unchanged on top, a band of LEGEND_HEIGHT rows below, the first
    square (x 7..16, y 7..16 of the band) filled with the first entry's colour, the second's
    right of the first label."""
    from socialdrive.sim.recording import LEGEND_HEIGHT, with_legend

    frame = np.random.default_rng(0).integers(0, 255, (40, 300, 3), dtype=np.uint8)
    out = with_legend([frame, frame], [("AV", (50, 200, 0)), ("FV", (100, 200, 255))], "x")
    assert len(out) == 2 and out[0].shape == (40 + LEGEND_HEIGHT, 300, 3)
    assert np.array_equal(out[0][:40], frame)
    band = out[0][40:]
    assert band[10, 10].tolist() == [50, 200, 0]
    row = band[10]
    blue = np.flatnonzero((row == [100, 200, 255]).all(axis=1))
    assert blue.size and blue.min() > 20  # the second square, after the first label
    assert with_legend([], [("AV", (0, 0, 0))]) == []
