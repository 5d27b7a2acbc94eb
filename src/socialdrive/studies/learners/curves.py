"""Fig. 12: training return per episode, mean and band over seeds, one line per method."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np


def smooth(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (shorter at the start, never shifted into the future)."""
    c = np.cumsum(np.insert(np.asarray(x, float), 0, 0.0))
    idx = np.arange(1, x.size + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def draw_reward_curves(ax, returns: Mapping[str, Sequence[np.ndarray]], window: int = 100) -> None:
    """Fig. 12 on a matplotlib axis: `returns[method]` = one array of episode returns per seed
    (truncated to the shortest); the trailing mean over `window` episodes, mean over seeds, band
    min..max over seeds."""
    for method, runs in returns.items():
        runs = [np.asarray(r, float) for r in runs if len(r)]
        if not runs:
            continue
        n = min(r.size for r in runs)
        curves = np.stack([smooth(r[:n], window) for r in runs])
        mean = curves.mean(axis=0)
        ep = np.arange(n)
        (line,) = ax.plot(ep, mean, label=f"{method} ({len(runs)} seed{'s' * (len(runs) > 1)})",
                          lw=1.5)
        if len(runs) > 1:
            ax.fill_between(ep, curves.min(axis=0), curves.max(axis=0), color=line.get_color(),
                            alpha=0.15, lw=0)
    ax.set_xlabel("training episode")
    ax.set_ylabel(f"episode return (trailing mean of {window})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")


def reward_curves_png(returns: Mapping[str, Sequence[np.ndarray]], window: int = 100) -> bytes:
    """Fig. 12 as PNG bytes: `returns[method]` = one array of episode returns per seed
    (truncated to the shortest)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    try:
        draw_reward_curves(ax, returns, window)
        ax.set_title("Reward curves: mean over seeds, band = min..max over seeds")
        fig.tight_layout()
        return figure_png(fig, dpi=120)
    finally:
        plt.close(fig)


def figure_png(fig, dpi: int) -> bytes:
    """A matplotlib figure as PNG bytes (written with the other files of its set)."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    return buf.getvalue()


def episode_returns(files) -> np.ndarray:
    """The training return of each episode of a run (`folder.RunFiles`), in order."""
    return np.array([float(r["return"]) for r in files.read_episodes()])
