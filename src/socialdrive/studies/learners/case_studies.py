"""Case studies: Fig. 13 and 14 on the paper's two scenes, and the same figure on any preset.

The policy runs in the same wrapped vector env it was trained in (one env, highway-env backend,
so the scene can be rendered), so it sees exactly what it saw in training. Every simulation
frame is captured; the plot shows the AV's, FV's and every TV's speed, acceleration and
position, each TV's SVO (eq. 2) and P(yield) over time (with the values the policy saw at its
decisions), each TV's hidden intention in the legend, the AV's new follower and new leader in
the target lane, and the lane change marked.

* `write_cases`: the paper's scenes, presets `paper-case-1` (yielding TV) and `paper-case-2`
  (passing TV), `case1`/`case2` `.gif`/`.png` (what `reproduce` writes on the paper's world).
* `write_preset_cases`: on any preset, the two scenes picked by a fixed rule (`select_scenes`;
  docs/case-studies.md, "A preset's scenes"), each played by every policy
  given, `<scene>_<method slug>.gif`/`.png` and `cases.json`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from socialdrive.agents.base import Agent
from socialdrive.agents.methods import ObservationKind, get_method
from socialdrive.agents.observations import values_of_rows
from socialdrive.atomic import atomic_write, atomic_write_text
from socialdrive.features.evidence import KINEMATIC_SERIES, recorded_keys_of, trajectory_values
from socialdrive.features.interaction import FEATURES
from socialdrive.intent.posterior import posterior_yield
from socialdrive.provenance import command_line, git_revision
from socialdrive.runs.envs import make_method_env, resolve_model
from socialdrive.runs.evaluate import EVAL_SEED
from socialdrive.runs.folder import method_slug
from socialdrive.sim.actions import LANE_LEFT, LANE_RIGHT
from socialdrive.sim.config import INTENTIONS, PASSING, YIELDING, make_config
from socialdrive.sim.constants import tv_roles
from socialdrive.sim.episode_stats import outcome_of
from socialdrive.sim.recording import (
    capture_frame,
    check_video_path,
    prepare_rendering,
    with_legend,
    write_video,
)
from socialdrive.studies.learners.names import CASE_METHODS  # noqa: F401  (re-exported)

CASE_PRESETS = {"case1": "paper-case-1", "case2": "paper-case-2"}
#: the scenes of `select_scenes`, named by the case TV's hidden intention
SCENES = INTENTIONS
#: the scene seeds are EVAL_SEED + i, i < MAX_SCENE_SEEDS (held out: never a training episode)
SCENE_SEED_BASE = EVAL_SEED
MAX_SCENE_SEEDS = 200
#: the GIF's colour of a TV by its hidden intention (the AV is highway-env's green, the FV its
#: light blue; a crashed vehicle is drawn red)
TV_COLORS_RGB = {YIELDING: (255, 150, 40), PASSING: (160, 90, 220)}
#: the GIF's legend band (`recording.with_legend`): highway-env draws the AV (its ego vehicle)
#: in EGO_COLOR and the FV (an IDM vehicle) in BLUE
GIF_LEGEND = [("AV", (50, 200, 0)), ("FV", (100, 200, 255)),
              ("TV that yields", TV_COLORS_RGB[YIELDING]),
              ("TV that passes", TV_COLORS_RGB[PASSING]), ("crashed", (255, 100, 100))]
#: the plot's colours, the GIF's: the AV green, the FV light blue, each TV by its intention,
#: several TVs of one intention in shades of it (the first TV of that intention the GIF's)
_AV_FV_LINES = {"av": "#2ca02c", "fv": "#4aa8e0"}
_TV_SHADES = {YIELDING: ["#ff961e", "#b35900", "#ffc27a", "#7a3d00"],
              PASSING: ["#a05adc", "#5e2a8c", "#cfa8f0", "#3d1a5c"]}


def run_case(agent: Agent, method: str, preset: str, seed: int = 0, model=None,
             video: str | Path | None = None, display_model=None,
             config: dict[str, Any] | None = None) -> dict[str, Any]:
    """Play one episode of `preset` (episode seed `seed`; `config`: env config overrides laid
    over the preset, e.g. a run's `env_config`); returns the frame table (every vehicle, each
    TV's features and P(yield)), the actions, the P(yield) the policy saw at each decision, the
    TVs' hidden intentions, the new follower and the outcome.

    `display_model`: the intention model of the per-frame P(yield) curves when the method
    itself sees none (DQN); by default the method's own model (none for DQN).
    """
    m = get_method(method)
    intent_model = resolve_model(m, model)
    if video is not None:
        check_video_path(video)  # before any work
        prepare_rendering("rgb_array")  # before the first render: not SDL's dummy driver
    env = make_method_env(m, 1, "highway", {**(config or {}), "preset": preset}, intent_model,
                          render_mode="rgb_array" if video is not None else None)
    base = env.unwrapped.envs[0].unwrapped
    frames: list[tuple] = []
    status: list[tuple[int | None, bool]] = []  # (new follower, lane change completed) per frame
    images: list[np.ndarray] = []

    def capture() -> None:
        frames.append(base.trace[-1])
        status.append((base.follower, bool(base.lane_change_completed)))
        if video is not None:
            capture_frame(base, images)

    try:
        obs, info = env.reset(seed=seed)
        names = base.trace_names()
        intentions = tuple(base.tv_intentions)
        for tv, intention in zip(base.tvs, intentions, strict=True):
            tv.color = TV_COLORS_RGB[intention]  # the picture only
        base.frame_callback = capture
        capture()
        k = len(intentions)
        actions: list[tuple[float, int]] = []
        seen: list[tuple[float, list[float]]] = []
        while True:
            if m.observation.shows_p_yield:
                seen.append((float(base.time), [float(p) for p in seen_p_yield(m, obs, info, k)]))
            a = agent.act(obs, deterministic=True)
            actions.append((float(base.time), int(np.asarray(a).reshape(-1)[0])))
            obs, _, terminated, truncated, infos = env.step(a)
            info = infos
            if terminated[0] or truncated[0]:
                final = {key: infos["final_info"][key][0] for key in (
                    "crashed", "success", "tv_intention", "tv_intentions", "follower_intention")}
                frames.pop()  # the autoreset's first frame of the next episode
                status.pop()
                if images:
                    images.pop()
                break
    finally:
        base.frame_callback = None
        env.close()
    table = pd.DataFrame(frames, columns=names)
    roles = tv_roles(k)
    shown = intent_model if intent_model is not None else display_model
    # per-frame P(yield) curves when the shown model's features need only the vehicles'
    # kinematics (a feature reading the TV's lane leader, RES: only the decisions' values)
    per_frame = shown is not None and set(recorded_keys_of(shown.features)) <= set(
        KINEMATIC_SERIES)
    for j, role in enumerate(roles):
        series = {"av_x": table.av_x, "av_v": table.av_speed, "av_a": table.av_acc,
                  "tv_x": table[f"{role}_x"], "tv_v": table[f"{role}_speed"],
                  "tv_a": table[f"{role}_acc"]}
        feats = _as_online_at_reset(trajectory_values(FEATURES, series, "case trace"), series)
        for key, v in feats.items():
            table[f"{role}_{key}"] = v
            if j == 0:
                table[key] = v  # TV 0's columns unprefixed
        if per_frame:
            table[f"{role}_p_yield"] = posterior_yield(shown, _as_online_at_reset(
                trajectory_values(shown.features, series, "case trace"), series))
            if j == 0:
                table["p_yield"] = table[f"{role}_p_yield"]
    done = [i for i, (_, completed) in enumerate(status) if completed]
    if video is not None:
        write_video(with_legend(images, GIF_LEGEND, f"the AV: {m.name}"), video,
                    fps=base.config["simulation_frequency"])
    return {"frames": table, "actions": actions, "outcome": final, "preset": preset,
            "seed": seed, "method": m.name, "tv_intentions": intentions,
            "follower": status[-1][0], "done_frame": done[0] if done else None,
            "seen_p_yield": seen, "sees_p_yield": m.observation.shows_p_yield,
            # what the per-frame curves and the dots are: the policy's own network, or (a
            # belief method, DQN) the network drawn beside what the policy saw
            "sees_network": intent_model is not None,
            "seen_source": "belief filter" if m.observation.kind is ObservationKind.BELIEF
            else "network"}


def seen_p_yield(m, obs, info, k: int) -> np.ndarray:
    """(k,) the P(yield) of each TV in env 0's observation `obs`: its last k numbers, or with
    aligned inputs the (flag, P(yield)) pair of the Kinematics row showing the TV (nan for a TV
    no row shows)."""
    obs = np.asarray(obs)
    if not m.observation.aligned:
        return obs[0, -k:].astype(np.float64)
    shown = np.asarray(info["obs_rows"])
    shown = shown.reshape(shown.shape[0], -1)[:1]
    return values_of_rows(obs[:1, -2 * shown.shape[1]:], shown, k)[0]


def case_tv(case: dict[str, Any]) -> int:
    """The TV whose intention names the scene: the new follower (the TV the AV cut in front
    of), or TV 0 when there is none (no lane change completed, or the AV merged behind every
    TV). docs/case-studies.md, "A preset's scenes"."""
    return 0 if case["follower"] is None else int(case["follower"])


def new_leader(case: dict[str, Any]) -> int | None:
    """The TV directly ahead of the AV in the target lane when the lane change was completed
    (the new follower's leader), or None (no lane change completed, or no TV ahead then)."""
    i = case["done_frame"]
    if i is None:
        return None
    row = case["frames"].iloc[i]
    ahead = [(row[f"{r}_x"], j) for j, r in enumerate(tv_roles(len(case["tv_intentions"])))
             if row[f"{r}_x"] > row["av_x"]]
    return min(ahead)[1] if ahead else None


def _tv_label(case: dict[str, Any], j: int) -> str:
    label = f"TV {j} ({case['tv_intentions'][j]})"
    if j == case["follower"]:
        label += ", new follower"
    if j == new_leader(case):
        label += ", new leader"
    return label


def _as_online_at_reset(feats: dict[str, np.ndarray], series) -> dict[str, np.ndarray]:
    """The features of a case's frames with frame 0's as the simulator gives them online at
    the reset (`step_values` on the first frame as both of the last two frames: no
    displacement yet), the value the policy saw there; a recording's trajectory form repeats
    frame 1's displacement at frame 0 instead (`features.paper.displacements`)."""
    from socialdrive.features.evidence import step_values

    first = {k: np.asarray(v, dtype=np.float64)[:1] for k, v in series.items()}
    state = {**first, **{f"{k}_prev": first[k] for k in ("av_x", "tv_x")}}
    at_reset = step_values(tuple(feats), state, "case trace (reset)")
    out = {}
    for key, v in feats.items():
        v = np.array(v, dtype=np.float64)
        if len(v):
            v[0] = float(np.asarray(at_reset[key]).reshape(-1)[0])
        out[key] = v
    return out


def _outcome(case: dict[str, Any]) -> str:
    o = case["outcome"]
    return outcome_of(o["crashed"], o["success"])


def plot_case(case: dict[str, Any], path: str | Path, title: str) -> Path:
    """Write `case_figure` as a PNG."""
    fig = case_figure(case, title)  # selects matplotlib's Agg backend first
    import matplotlib.pyplot as plt

    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)


def case_figure(case: dict[str, Any], title: str):
    """The case's matplotlib figure: speed, acceleration, longitudinal and lateral position of
    the AV, the FV and every TV (the AV's lane-change decisions marked); each TV's SVO and
    P(yield); the AV's centre crossing into the target lane (dashed) and the lane change
    completed (dotted)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = case["frames"]
    t = f.t.to_numpy()
    k = len(case["tv_intentions"])
    roles = tv_roles(k)
    lc = f.index[f.av_lane != f.av_lane.iloc[0]]
    t_lc = float(t[lc[0]]) if len(lc) else None
    t_done = None if case["done_frame"] is None else float(t[case["done_frame"]])
    focus = case_tv(case)
    colors = dict(_AV_FV_LINES)
    for j, role in enumerate(roles):
        intention = case["tv_intentions"][j]
        nth = case["tv_intentions"][:j].count(intention)
        colors[role] = _TV_SHADES[intention][nth % len(_TV_SHADES[intention])]
    labels = {"av": "AV", "fv": "FV", **{r: _tv_label(case, j) for j, r in enumerate(roles)}}
    widths = {r: (2.2 if j == focus else 1.2) for j, r in enumerate(roles)}
    panels = [("speed (m/s)", "speed"), ("acceleration (m/s²)", "acc"),
              ("longitudinal position (m)", "x"), ("lateral position (m)", "y")]
    fig, axes = plt.subplots(6, 1, figsize=(8, 14), sharex=True)
    for ax, (label, field) in zip(axes[:4], panels, strict=True):
        for role in ("av", "fv", *roles):
            ax.plot(t, f[f"{role}_{field}"], color=colors[role], lw=widths.get(role, 1.5),
                    label=labels[role])
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7, ncol=2 if k > 1 else 3)
    lat = axes[3]
    lat.invert_yaxis()  # the leftmost lane (y = 0) on top, as in the GIF
    lanes = int(max(f.av_lane.max(), f.av_lane.iloc[0], *(f[f"{r}_lane"].max() for r in roles))) + 1
    names = {int(f.av_lane.iloc[0]): " (AV's)", int(f.tv_lane.iloc[0]): " (TVs')"}
    lat.set_yticks([4.0 * i for i in range(lanes)],
                   [f"lane {i}{names.get(i, '')}" for i in range(lanes)], fontsize=7)
    steps = np.array([s for s, _ in case["actions"]])
    acts = np.array([a for _, a in case["actions"]])
    at = np.clip(np.searchsorted(t, steps), 0, len(t) - 1)
    av_y = f.av_y.to_numpy()
    marks = []
    for action, marker, name in ((LANE_LEFT, "^", "LANE_LEFT"), (LANE_RIGHT, "v", "LANE_RIGHT")):
        pick = at[acts == action]
        if len(pick):
            marks += lat.plot(t[pick], av_y[pick], marker, ms=5, color="k",
                              label=f"the AV decides {name}")
    if marks:
        lat.legend(handles=marks, fontsize=7, loc="lower right")
    for role in roles:
        axes[4].plot(t, f[f"{role}_SVO"], color=colors[role], lw=widths[role])
    axes[4].set_ylabel("TV's SVO (deg)" if k == 1 else "each TV's SVO (deg)")
    for j, role in enumerate(roles):
        if f"{role}_p_yield" in f:
            axes[5].plot(t, f[f"{role}_p_yield"], color=colors[role], lw=widths[role],
                         label=f"TV {j}, every frame" if case["sees_network"]
                         else f"TV {j}, network, every frame")
    if case["seen_p_yield"]:
        ts = np.array([s for s, _ in case["seen_p_yield"]])
        ps = np.array([p for _, p in case["seen_p_yield"]])
        for j, role in enumerate(roles):
            axes[5].plot(ts, ps[:, j], "o", ms=3.5, color=colors[role],
                         label=f"TV {j}, seen at the policy's decisions"
                         if case["seen_source"] == "network"
                         else f"TV {j}, {case['seen_source']} at the policy's decisions")
    if axes[5].lines:
        axes[5].legend(fontsize=7, ncol=2 if k > 1 else 1)
    axes[5].set_ylim(-0.02, 1.02)
    axes[5].set_ylabel("P(yield)" if case["sees_network"]
                       else f"P(yield)\n(input: the {case['seen_source']}'s)"
                       if case["sees_p_yield"] else "P(yield)\n(not an input of this policy)")
    axes[5].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        if t_lc is not None:
            ax.axvline(t_lc, color="k", ls="--", lw=0.8)
        if t_done is not None:
            ax.axvline(t_done, color="k", ls=":", lw=0.8)
    o = case["outcome"]
    when = ("the AV stays in its lane" if t_lc is None else
            f"dashed: the AV's centre enters the target lane, t = {t_lc:.1f} s"
            + ("" if t_done is None else
               f"; dotted: lane change completed (within 1 m of its centre), {t_done:.1f} s"))
    intent = (f"TV {o['tv_intention']}" if k == 1 else
              f"case TV: TV {focus} ({case['tv_intentions'][focus]})")
    fig.suptitle(f"{title}: {case['preset']}, {intent}, outcome {_outcome(case)}\n{when}",
                 fontsize=9)
    fig.tight_layout()
    return fig


def write_cases(agent: Agent, out: str | Path, method: str = "DQN-YI", label: str = "DQN-YI (seed 0)",
                model=None, seed: int = 0, log=print) -> dict[str, Any]:
    """Fig. 13 and 14 as `reproduce` writes them: `out/caseN.gif` and `out/caseN.png` for each
    of `CASE_PRESETS`, episode seed `seed`; returns each case's outcome."""
    out = Path(out)
    result = {}
    for name, preset in CASE_PRESETS.items():
        case = run_case(agent, method, preset, seed=seed, model=model, video=out / f"{name}.gif")
        plot_case(case, out / f"{name}.png", f"{label}, {name}")
        result[name] = {key: (v if isinstance(v, str) else bool(v)) for key, v in case["outcome"].items()
                        if key in ("crashed", "success", "tv_intention")}
        log(f"  {name} ({preset}): {result[name]}; {len(case['frames'])} frames, wrote "
            f"{out / (name + '.gif')}, {out / (name + '.png')}")
    return result


@dataclass(frozen=True)
class CasePolicy:
    """One policy of `write_preset_cases`: the agent, its method and the plots' label."""

    agent: Agent
    method: str
    label: str


def check_case_preset(preset: str, config: dict[str, Any] | None = None) -> None:
    """ValueError naming the preset when it is unknown, or fixes the TVs' intention (then one
    of the two scenes cannot exist: `paper-case-1/-2` are the paper's scenes, `write_cases`)."""
    full = make_config({**(config or {}), "preset": preset})
    if full["tv_intention"] is not None:
        raise ValueError(f"preset {preset!r} fixes every TV's intention "
                         f"({full['tv_intention']}): a preset's case studies need a yielding "
                         f"and a passing scene; the paper's two scenes are drawn without a "
                         f"preset (or with preset 'paper')")


def select_scenes(agent: Agent, method: str, preset: str, model=None,
                  seed_base: int = SCENE_SEED_BASE, max_seeds: int = MAX_SCENE_SEEDS,
                  config: dict[str, Any] | None = None) -> dict[str, int]:
    """The rule of docs/case-studies.md ("A preset's scenes"): for each scene
    of `SCENES`, the first episode seed seed_base + i (i < max_seeds) whose case TV (`case_tv`,
    with this policy) has that hidden intention. ValueError naming the preset when a scene has
    no seed."""
    found: dict[str, int] = {}
    for seed in range(seed_base, seed_base + max_seeds):
        case = run_case(agent, method, preset, seed=seed, model=model, config=config)
        found.setdefault(case["tv_intentions"][case_tv(case)], seed)
        if len(found) == len(SCENES):
            break
    missing = [s for s in SCENES if s not in found]
    if missing:
        raise ValueError(f"preset {preset!r}: no {' or '.join(missing)} case in the episode seeds "
                         f"{seed_base}..{seed_base + max_seeds - 1} (with {method})")
    return {s: found[s] for s in SCENES}


def case_files(out: str | Path, methods: Sequence[str]) -> list[Path]:
    """The files `write_preset_cases` writes in `out`."""
    out = Path(out)
    return [out / f"{scene}_{method_slug(m)}.{ext}" for scene in SCENES for m in methods
            for ext in ("gif", "png")] + [out / "cases.json"]


def write_preset_cases(policies: Sequence[CasePolicy], preset: str, out: str | Path,
                       model=None, log=print,
                       config: dict[str, Any] | None = None) -> dict[str, Any]:
    """The case studies on `preset`: the two scenes of `select_scenes` with the first policy,
    each played by every policy (same seeds: same initial conditions and intentions); writes
    `out/<scene>_<method slug>.gif`/`.png` and `out/cases.json` (the rule's seeds, each
    episode's intentions, case TV, new follower and outcome, command and revision); returns
    what `cases.json` holds. `model`: the intention model of the methods that see P(yield);
    `config`: env config overrides over the preset (a run's `env_config`)."""
    check_case_preset(preset, config)
    if not policies:
        raise ValueError("write_preset_cases: no policy given")
    slugs = [method_slug(p.method) for p in policies]
    if len(set(slugs)) != len(slugs):
        raise ValueError(f"write_preset_cases: one policy per method, got {[p.method for p in policies]}")
    for p in policies:
        get_method(p.method)
    out = Path(out)
    first = policies[0]
    seeds = select_scenes(first.agent, first.method, preset, model, config=config)
    log(f"  case studies on {preset}: scenes {seeds} (the first seeds from {SCENE_SEED_BASE} "
        f"whose case TV yields / passes, with {first.label})")
    shown = next((resolve_model(get_method(p.method), model) for p in policies
                  if get_method(p.method).observation.sees_intention), None)
    episodes = []
    for scene, seed in seeds.items():
        for p, slug in zip(policies, slugs, strict=True):
            gif, png = out / f"{scene}_{slug}.gif", out / f"{scene}_{slug}.png"
            case = run_case(p.agent, p.method, preset, seed=seed, model=model, video=gif,
                            display_model=shown, config=config)
            plot_case(case, png, f"{p.label}, {scene} case (seed {seed})")
            row = {"scene": scene, "seed": seed, "method": p.method, "label": p.label,
                   "tv_intentions": list(case["tv_intentions"]), "case_tv": case_tv(case),
                   "new_follower": case["follower"], "new_leader": new_leader(case),
                   "outcome": _outcome(case), "frames": len(case["frames"]),
                   "gif": gif.name, "png": png.name}
            episodes.append(row)
            log(f"  {scene} seed {seed}, {p.label}: case TV {row['case_tv']} "
                f"({row['tv_intentions'][row['case_tv']]}), {row['outcome']}; "
                f"{row['frames']} frames, wrote {gif}, {png}")
    result = {"preset": preset, "env_config": {**(config or {}), "preset": preset},
              "seed_base": SCENE_SEED_BASE, "max_seeds": MAX_SCENE_SEEDS,
              "selected_with": first.label, "seeds": seeds, "episodes": episodes,
              "command": command_line(), "revision": git_revision()}
    atomic_write_text(out / "cases.json", json.dumps(result, indent=2) + "\n")
    return result
