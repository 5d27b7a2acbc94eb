"""The belief filter against the paper's network: how early each tells a yielder from a passer.

`compare_beliefs` runs N batch episodes of a scripted AV policy (each env's first episode) and
records at every policy step, before the step's action, P(yield) of every TV from the belief
filter (`socialdrive.sim.belief.BeliefFilter`) and from an intention model's network (by
default the packaged ``sim`` model, as DQN-YI computes it: `agents.observations.yield_probability`
of the interaction state, pair by pair).  Per episode:

* the **commit step** c: the first policy step whose action takes the AV's target lane off its
  start lane (the lane-change decision);
* the **case TV**: the TV the AV merges in front of, the nearest TV behind it at the first
  policy step the AV is in another lane than its start lane (the rule of
  `socialdrive.sim.interactions.case_tv`, there at the lane-change frame); none behind: the
  nearest ahead;
* the label: that TV's hidden intention.

Episodes without a lane change are dropped (counted).  `auc_by_offset` then gives, at each
offset of `OFFSETS` (s from the commit: -3.0 is 3 s before, +1.0 one second after), the AUC of
each source's P(yield) of the case TV at step c + offset * policy_frequency against the
label, over the episodes that have that step, with percentile bootstrap intervals over
episodes (the same resample for both sources, and the interval of their difference).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from socialdrive.bounds import POSITIVE_INTEGER, check_bounds
from socialdrive.intent.model import IntentModel
from socialdrive.sim.constants import AV, TV, YIELDING

#: s from the commit step at which the AUC is reported (negative: before)
OFFSETS = (-3.0, -2.0, -1.0, -0.5, 0.0, 1.0)
#: the presets the comparison is run on by default
DEFAULT_PRESETS = ("us101", "interactive")
SOURCES = ("filter", "network")
N_BOOT = 2000


def auc(labels: Sequence[bool] | np.ndarray, scores: Sequence[float] | np.ndarray) -> float:
    """The area under the ROC curve: P(score of a positive > score of a negative), ties
    counting one half (the Mann-Whitney U over n_pos n_neg); nan without both classes."""
    y = np.asarray(labels, dtype=bool)
    s = np.asarray(scores, dtype=float)
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return math.nan
    try:
        from sklearn.metrics import roc_auc_score
    except ImportError:  # the same number from the ranks
        from scipy.stats import rankdata

        ranks = rankdata(s)
        return float((ranks[y].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))
    return float(roc_auc_score(y, s))


def auc_rows(labels: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """`auc` of each row of (B, n) labels and scores at once (the bootstrap's resamples), by
    the ranks (ties averaged): (sum of the positives' ranks - n_pos (n_pos + 1) / 2) / (n_pos
    n_neg); nan in a row without both classes."""
    from scipy.stats import rankdata

    y = np.asarray(labels, dtype=bool)
    ranks = rankdata(np.asarray(scores, dtype=float), axis=1)
    n_pos = y.sum(axis=1)
    n_neg = y.shape[1] - n_pos
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (np.where(y, ranks, 0.0).sum(axis=1) - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg)
    return np.where((n_pos > 0) & (n_neg > 0), u, np.nan)


@dataclass
class BeliefTraces:
    """What `compare_beliefs` recorded of the episodes with a lane change (one entry each)."""

    preset: str
    policy: str
    episodes: int
    policy_frequency: float
    #: per kept episode: the label (True: the case TV yields), the commit step, the case TV, and
    #: the case TV's P(yield) at every policy step of the episode, (T_i,) per source
    yields: list[bool] = field(default_factory=list)
    commit: list[int] = field(default_factory=list)
    case_tv: list[int] = field(default_factory=list)
    p: dict[str, list[np.ndarray]] = field(default_factory=lambda: {s: [] for s in SOURCES})
    dropped: int = 0
    #: the sources, in order: the filter and the network, then estimators of your own
    sources: tuple[str, ...] = SOURCES

    def at_offset(self, offset: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(labels, source -> scores) of the episodes with a step `offset` s from the commit."""
        shift = int(round(offset * self.policy_frequency))
        keep = [i for i, c in enumerate(self.commit)
                if 0 <= c + shift < len(self.p[SOURCES[0]][i])]
        labels = np.array([self.yields[i] for i in keep], dtype=bool)
        scores = {s: np.array([self.p[s][i][self.commit[i] + shift] for i in keep])
                  for s in self.sources}
        return labels, scores


def _case_tv(x: np.ndarray) -> int:
    """x (V,) of one env: the nearest TV behind the AV (tv_x - av_x <= 0, the first on ties),
    else the nearest ahead (`socialdrive.sim.interactions.case_tv`'s rule)."""
    xs = x[TV:]
    behind = xs - x[AV] <= 0
    if behind.any():
        return int(np.argmax(np.where(behind, xs, -np.inf)))
    return int(np.argmin(xs))


def compare_beliefs(episodes: int, config: Mapping[str, Any] | None = None,
                    policy: str = "merge", seed: int = 0, model: IntentModel | None = None,
                    belief_settings=None,
                    estimators: Mapping[str, Any] | None = None) -> BeliefTraces:
    """`episodes` batch episodes of the scripted `policy` (env i's scenario from the stream
    seed + i), each env's first episode; the module docstring's records. `estimators`: name ->
    an intention estimator of your own (`agents.estimators`), a source beside the two."""
    from socialdrive.agents.estimators import checked
    from socialdrive.agents.observations import interaction_arrays, state_keys, yield_probability
    from socialdrive.sim.batch.policies import make_batch_policy
    from socialdrive.sim.batch.vector_env import BatchVectorEnv
    from socialdrive.sim.belief import BeliefFilter, BeliefSettings

    check_bounds({"episodes": episodes}, {"episodes": POSITIVE_INTEGER}, what="intent belief:")
    if model is None:
        from socialdrive.intent import load_default_model

        model = load_default_model("sim")
    env = BatchVectorEnv(episodes, dict(config or {}), seed=seed)
    env.reset()
    sim, n, k = env.sim, episodes, env.tv_count
    act = make_batch_policy(policy, seed=np.random.SeedSequence([seed, 1]))
    filt = BeliefFilter(env.config, n, k, belief_settings or BeliefSettings())
    yields = sim.intentions == YIELDING  # (n, k), the first episodes' (an autoreset redraws)
    start = sim.start_lane
    own = dict(estimators or {})
    clash = [name for name in own if name in SOURCES]
    if clash:
        raise ValueError(f"an estimator of your own may not be named {clash[0]!r}")
    sources = (*SOURCES, *own)
    for est in own.values():
        est.reset(n, k, env.config)
    series: dict[str, list[np.ndarray]] = {s: [] for s in sources}
    commit = np.full(n, -1)
    merged_tv = np.full(n, -1)
    length = np.zeros(n, dtype=np.int64)  # policy steps of each first episode
    live = np.ones(n, dtype=bool)
    inter = env.interaction_state()
    fresh = np.ones(n, dtype=bool)
    t = 0
    while live.any():
        for name, est in own.items():
            state = interaction_arrays(inter, n, k, name, tuple(est.keys))
            series[name].append(checked(est.estimate(state, fresh.copy()), (n, k), est))
        series["filter"].append(filt.update(inter, fresh).copy())
        fresh[:] = False
        series["network"].append(yield_probability(
            model, interaction_arrays(inter, n, k, "intent belief", state_keys(model))
        ).reshape(n, k))
        actions = act(sim)
        _, _, term, trunc, info = env.step(actions)
        done = term | trunc
        s = sim.state
        # after the action: the target lane (the decision) and the lane (the lane change); an
        # ended env's own last state from final_info (the autoreset has replaced its state),
        # where its lane stands for its target lane
        target, lane_now, x = s.target_lane[:, AV].copy(), s.lane[:, AV].copy(), s.x.copy()
        if done.any():
            fin = info["final_info"]["interaction"]
            lane_now[done] = np.asarray(fin["av_lane"])[done]
            target[done] = lane_now[done]
            x[done, AV] = np.asarray(fin["av_x"])[done]
            x[done, TV:] = np.asarray(fin["tv_x"]).reshape(n, k)[done]
        committed_now = live & (commit < 0) & (target != start)
        commit[committed_now] = t
        changed = live & (merged_tv < 0) & (lane_now != start)
        for i in np.flatnonzero(changed):
            merged_tv[i] = _case_tv(x[i])
        t += 1
        length[live & done] = t
        live &= ~done
        inter = env.interaction_state()
    out = BeliefTraces(str((config or {}).get("preset") or "paper"), policy, episodes,
                       float(env.config["policy_frequency"]), p={s: [] for s in sources},
                       sources=sources)
    stacked = {src: np.stack(v) for src, v in series.items()}  # (T, n, k)
    for i in range(n):
        if commit[i] < 0 or merged_tv[i] < 0:
            out.dropped += 1
            continue
        j = int(merged_tv[i])
        out.yields.append(bool(yields[i, j]))
        out.commit.append(int(commit[i]))
        out.case_tv.append(j)
        for src in sources:
            out.p[src].append(stacked[src][:length[i], i, j].copy())
    return out


@dataclass(frozen=True)
class AucRow:
    offset: float
    n: int
    n_yield: int
    #: source -> (AUC, lo, hi); and the filter's minus the network's
    auc: dict[str, tuple[float, float, float]]
    difference: tuple[float, float, float]


def auc_by_offset(traces: BeliefTraces, offsets: Sequence[float] = OFFSETS,
                  n_boot: int = N_BOOT, seed: int = 0) -> list[AucRow]:
    """Per offset the AUC of each source with the percentile bootstrap 95 % over episodes (the
    same resamples for both: the difference's interval is paired)."""
    rng = np.random.default_rng(seed)
    rows = []
    for offset in offsets:
        labels, scores = traces.at_offset(offset)
        point = {s: auc(labels, scores[s]) for s in traces.sources}
        b = {s: np.zeros(0) for s in traces.sources}
        if labels.size and 0 < labels.sum() < labels.size:
            idx = rng.integers(0, labels.size, (n_boot, labels.size))  # the same for both
            b = {s: auc_rows(labels[idx], scores[s][idx]) for s in traces.sources}

        def interval(pt, values):
            ok = values[np.isfinite(values)]
            if not math.isfinite(pt) or ok.size == 0:
                return (pt, math.nan, math.nan)
            lo, hi = np.quantile(ok, [0.025, 0.975])
            return (pt, float(lo), float(hi))

        diff = b["filter"] - b["network"] if b["filter"].size else np.zeros(0)
        rows.append(AucRow(offset, int(labels.size), int(labels.sum()),
                           {s: interval(point[s], b[s]) for s in traces.sources},
                           interval(point["filter"] - point["network"], diff)))
    return rows


def _fmt(t: tuple[float, float, float], signed: bool = False) -> str:
    if not math.isfinite(t[0]):
        return "n/a"
    f = "{:+.3f}" if signed else "{:.3f}"
    if not math.isfinite(t[1]):
        return f.format(t[0])
    return f"{f.format(t[0])} [{f.format(t[1])}, {f.format(t[2])}]"


def auc_markdown(results: Sequence[tuple[BeliefTraces, list[AucRow]]], header: str) -> str:
    """The provenance `header` (command, revision), then per preset the AUC table."""
    lines = [header.rstrip("\n"), "",
             "# The belief filter against the paper's network: AUC of P(yield) of the case TV",
             "",
             "P(yield) of the TV the AV merges in front of (the nearest TV behind it at the lane "
             "change), at policy steps relative to the commit step (the first whose action takes "
             "the AV's target lane off its start lane), against the TV's hidden intention. "
             f"AUC with percentile bootstrap 95 % over episodes ({N_BOOT} resamples, the same "
             "for both sources: the difference is paired). filter: `socialdrive.sim.belief` "
             "(docs/intention-model.md, 'The belief filter'); network: the packaged `sim` "
             "Bayesian network (DQN-YI's input).", ""]
    for traces, rows in results:
        kept = len(traces.commit)
        lines += [f"## preset {traces.preset}, policy {traces.policy}", "",
                  f"{traces.episodes} episodes, {kept} with a lane change "
                  f"({traces.dropped} dropped); case TV yielding in "
                  f"{sum(traces.yields)} of {kept}.", "",
                  "| time from commit (s) | episodes | yielding | AUC filter | AUC network | "
                  "filter - network |" + "".join(f" AUC {s} |" for s in traces.sources[2:]),
                  "|---|---|---|---|---|---|" + "---|" * len(traces.sources[2:])]
        for r in rows:
            lines.append(f"| {r.offset:+.1f} | {r.n} | {r.n_yield} | {_fmt(r.auc['filter'])} | "
                         f"{_fmt(r.auc['network'])} | {_fmt(r.difference, True)} |"
                         + "".join(f" {_fmt(r.auc[s])} |" for s in traces.sources[2:]))
        lines.append("")
    return "\n".join(lines)


def auc_png(results: Sequence[tuple[BeliefTraces, list[AucRow]]], header: str) -> bytes:
    """AUC against the time from the commit, one panel per preset, both sources with their
    intervals; the command and revision written in the figure and in the PNG's metadata."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * len(results), 4.2))
    axes = fig.subplots(1, len(results), squeeze=False)[0]
    for ax, (traces, rows) in zip(axes, results, strict=True):
        t = np.array([r.offset for r in rows])
        colours = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
        for src, colour in zip(traces.sources, colours, strict=False):
            a = np.array([r.auc[src] for r in rows], dtype=float)
            ax.plot(t, a[:, 0], "o-", color=colour, label=src)
            ax.fill_between(t, a[:, 1], a[:, 2], color=colour, alpha=0.2)
        ax.axvline(0.0, color="gray", lw=0.8, ls="--")
        ax.axhline(0.5, color="gray", lw=0.8, ls=":")
        ax.set_ylim(0.3, 1.02)
        ax.set_xlabel("time from the lane-change decision (s)")
        ax.set_ylabel("AUC of P(yield), case TV")
        ax.set_title(f"{traces.preset} ({len(traces.commit)} episodes)")
        ax.legend(loc="lower right")
    fig.text(0.01, 0.005, header.strip().replace("\n", "   "), fontsize=6, va="bottom")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    buf = io.BytesIO()
    meta = dict(line.split(": ", 1) for line in header.strip().splitlines() if ": " in line)
    fig.savefig(buf, dpi=120, format="png",
                metadata={"Description": header.strip(), **{k.title(): v for k, v in meta.items()}})
    return buf.getvalue()
