"""Fig. 13 and 14: the trained DQN-YI on the presets `paper-case-1` and `paper-case-2`.

The policy runs in the same wrapped vector env it was trained in (one env, highway-env backend,
so the scene can be rendered), so it sees exactly what it saw in training. Every simulation
frame is captured; the plot shows the AV's, TV's and FV's speed, acceleration and positions,
the TV's SVO (eq. 2) and P(yield) over time, with the lane change marked.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.agents.base import Agent
from socialdrive.agents.methods import get_method
from socialdrive.atomic import atomic_write
from socialdrive.experiments.envs import make_method_env, resolve_model
from socialdrive.features.interaction import interaction_features
from socialdrive.intent.posterior import posterior_yield
from socialdrive.sim.highway.env import ROLES, TRACE_FIELDS
from socialdrive.sim.recording import (
    capture_frame,
    check_video_path,
    prepare_rendering,
    write_video,
)

CASE_PRESETS = {"case1": "paper-case-1", "case2": "paper-case-2"}
_NAMES = ["t"] + [f"{r}_{f}" for r in ROLES for f in TRACE_FIELDS] + ["tv_need"]


def run_case(agent: Agent, method: str, preset: str, seed: int = 0, model=None,
             video: str | Path | None = None) -> dict[str, Any]:
    """Play one episode of `preset`; returns the frame table, actions and the outcome."""
    m = get_method(method)
    intent_model = resolve_model(m, model)
    if video is not None:
        check_video_path(video)  # before any work
        prepare_rendering("rgb_array")  # before the first render: not SDL's dummy driver
    env = make_method_env(m, 1, "highway", {"preset": preset}, intent_model,
                          render_mode="rgb_array" if video is not None else None)
    base = env.unwrapped.envs[0].unwrapped
    frames: list[tuple] = []
    images: list[np.ndarray] = []

    def capture() -> None:
        frames.append(base.trace[-1])
        if video is not None:
            capture_frame(base, images)

    try:
        obs, _ = env.reset(seed=seed)
        base.frame_callback = capture
        capture()
        actions: list[tuple[float, int]] = []
        while True:
            a = agent.act(obs, deterministic=True)
            actions.append((float(base.time), int(np.asarray(a).reshape(-1)[0])))
            obs, _, terminated, truncated, infos = env.step(a)
            if terminated[0] or truncated[0]:
                final = {k: infos["final_info"][k][0] for k in ("crashed", "success",
                                                                   "tv_intention")}
                frames.pop()  # the autoreset's first frame of the next episode
                if images:
                    images.pop()
                break
    finally:
        base.frame_callback = None
        env.close()
    table = pd.DataFrame(frames, columns=_NAMES)
    feats = interaction_features(table.av_x, table.av_speed, table.av_acc,
                                 table.tv_x, table.tv_speed, table.tv_acc)
    for k, v in feats.items():
        table[k] = v
    if intent_model is not None:
        table["p_yield"] = posterior_yield(intent_model, feats)
    if video is not None:
        write_video(images, video, fps=base.config["simulation_frequency"])
    return {"frames": table, "actions": actions, "outcome": final, "preset": preset}


def plot_case(case: dict[str, Any], path: str | Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = case["frames"]
    t = f.t.to_numpy()
    lc = f.index[f.av_lane != f.av_lane.iloc[0]]
    t_lc = float(t[lc[0]]) if len(lc) else None
    panels = [("speed (m/s)", "speed"), ("acceleration (m/s²)", "acc"),
              ("longitudinal position (m)", "x")]
    fig, axes = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    colors = {"av": "tab:blue", "tv": "tab:purple", "fv": "tab:gray"}
    for ax, (label, field) in zip(axes[:3], panels, strict=True):
        for role in ("av", "tv", "fv"):
            ax.plot(t, f[f"{role}_{field}"], color=colors[role], label=role.upper())
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8, ncol=3)
    axes[3].plot(t, f.SVO, color="tab:purple")
    axes[3].set_ylabel("TV's SVO (deg)")
    if "p_yield" in f:
        axes[4].plot(t, f.p_yield, color="tab:green")
        steps = [s for s, _ in case["actions"]]
        idx = np.clip(np.searchsorted(t, steps), 0, len(t) - 1)
        axes[4].plot(t[idx], f.p_yield.to_numpy()[idx], "o", ms=3, color="tab:green",
                     label="at the agent's decisions")
        axes[4].legend(fontsize=8)
    axes[4].set_ylim(-0.02, 1.02)
    axes[4].set_ylabel("P(yield)")
    axes[4].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        if t_lc is not None:
            ax.axvline(t_lc, color="k", ls="--", lw=0.8)
    o = case["outcome"]
    outcome = "collision" if o["crashed"] else ("success" if o["success"] else "neither")
    fig.suptitle(f"{title}: {case['preset']}, TV {o['tv_intention']}, outcome {outcome}"
                 + ("" if t_lc is None else f", AV leaves its lane at t = {t_lc:.1f} s (dashed)"),
                 fontsize=10)
    fig.tight_layout()
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)


def write_cases(agent: Agent, out: str | Path, method: str = "DQN-YI", label: str = "DQN-YI (seed 0)",
                model=None, seed: int = 0, log=print) -> dict[str, Any]:
    """Fig. 13 and 14 as `reproduce` writes them: `out/caseN.gif` and `out/caseN.png` for each
    of `CASE_PRESETS`, episode seed `seed`; returns each case's outcome."""
    out = Path(out)
    result = {}
    for name, preset in CASE_PRESETS.items():
        case = run_case(agent, method, preset, seed=seed, model=model, video=out / f"{name}.gif")
        plot_case(case, out / f"{name}.png", f"{label}, {name}")
        result[name] = {k: (v if isinstance(v, str) else bool(v)) for k, v in case["outcome"].items()}
        log(f"  {name} ({preset}): {result[name]}; {len(case['frames'])} frames, wrote "
            f"{out / (name + '.gif')}, {out / (name + '.png')}")
    return result
