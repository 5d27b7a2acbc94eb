"""The endpoints beyond Table II's (studies/learners/endpoints.py, `voi.value.scripted_endpoints`):
a scripted policy played by `evaluate_policy` against a loop written here; H4's gap worked by
hand; a run's endpoints give its evaluation's rates again, and other episodes are refused; the
command end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from socialdrive.agents.methods import get_method
from socialdrive.runs.envs import make_method_env
from socialdrive.runs.evaluate import EVAL_SEED, EvalSettings, evaluate_policy, quotas
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.episode_stats import RecordEpisodes
from socialdrive.studies.learners.endpoints import endpoints_table, h4_gap
from tests.envs import FAST_ENV

US101 = {"preset": "us101"}


def test_a_scripted_policy_plays_in_evaluate_what_a_loop_written_here_plays():
    """`trusting` on us101, 6 envs, 12 episodes (2 per env): the outcome, the time to the lane
    change (its step / 2 decisions a second) and the courtesy (the simulator's ended
    `tv_brake_loss`, nan without a lane change) of each env's first two episodes."""
    n, episodes = 6, 12
    kernel = make_batch_policy("trusting", seed=np.random.SeedSequence([EVAL_SEED, 1]))
    rows = evaluate_policy(None, "DQN", episodes, n, env_config=US101,
                           state_policy=lambda venv: kernel(venv.sim))
    mine = make_batch_policy("trusting", seed=np.random.SeedSequence([EVAL_SEED, 1]))
    env = RecordEpisodes(make_method_env(get_method("DQN"), n, "batch", US101))
    sim = env.unwrapped.sim
    env.reset(seed=EVAL_SEED)
    want, count, quota = [], np.zeros(n, dtype=int), quotas(episodes, n)
    while len(want) < episodes:
        env.step(mine(sim))
        for i, o in env.finished:
            if count[i] < quota[i]:
                lc = o.lane_change_step
                want.append((i, int(count[i]), o.crashed, o.success,
                             math.nan if lc is None else lc / 2.0,
                             math.nan if lc is None else float(sim.ended_tv_brake_loss[i])))
            count[i] += 1
    want.sort()
    got = [(r["env"], r["index"], r["crashed"], r["success"], r["lane_change_s"], r["courtesy"])
           for r in rows]
    assert len(got) == len(want) == episodes
    for g, w in zip(got, want, strict=True):
        assert g[:4] == w[:4]
        assert g[4:] == pytest.approx(w[4:], nan_ok=True)
    assert any(math.isfinite(g[5]) and g[5] > 0 for g in got)  # TVs braked for the AV
    with pytest.raises(ValueError, match="an agent or a state_policy"):
        evaluate_policy(None, "DQN", 2, 2, env_config=US101)


def test_h4_gap_worked_by_hand():
    """planner 99.9 % over 5000 episodes; the best learner A (95 and 97 %: mean 96, sd
    0.01414, se 0.01): gap 3.9 points, se_p = sqrt(0.999 x 0.001 / 5000) = 0.000447, half-width
    1.96 x sqrt(0.01^2 + 0.000447^2) = 0.019619."""
    h = h4_gap({"success_rate": 0.999, "episodes": 5000},
               {"A": [0.95, 0.97], "B": [0.90, 0.92]})
    assert h["best"] == "A" and h["seeds"] == 2
    assert h["gap"] == pytest.approx(0.039)
    assert (h["lo"], h["hi"]) == pytest.approx((0.039 - 0.019619, 0.039 + 0.019619), abs=2e-6)
    assert h["closed"] is False
    assert h4_gap({"success_rate": 0.95, "episodes": 5000}, {"A": [0.94, 0.97]})["closed"]


def _summary(success, collision, time=2.0, courtesy=30.0):
    s = {"episodes": 100}
    for k, v in (("success_rate", success), ("collision_rate", collision),
                 ("neither_rate", 1 - success - collision), ("time_to_merge", time),
                 ("courtesy", courtesy)):
        s.update({k: v, f"{k}_lo": v, f"{k}_hi": v})
    return s


def test_the_table_has_a_row_per_learner_and_scripted_policy_and_h4():
    md, csv = endpoints_table({"DQN": [_summary(0.9, 0.1), _summary(0.92, 0.08)]},
                              {"planner-blind": _summary(0.99, 0.01, 1.5, 40.0)})
    assert "| DQN | 2 | 91.00 [" in md and "| planner-blind | scripted | 99.00 [" in md
    assert "**H4**" in md and "DQN (2 seeds), 91.00 % = +8.00" in md
    assert csv.splitlines()[0].startswith("policy,seeds,success_rate,success_rate_lo")
    assert csv.splitlines()[-1].startswith("H4 DQN,2,")


def test_the_command_writes_the_endpoints_of_a_folder_and_checks_its_episodes(tmp_path):
    from socialdrive.cli import app
    from socialdrive.studies.learners.reproduce import ReproduceSettings, reproduce

    out = tmp_path / "r"
    reproduce(ReproduceSettings(out=out, methods=("DQN",), seeds=2, train_episodes=3,
                                eval_episodes=6, eval_num_envs=3, jobs=1, checkpoint_every=2,
                                env_config=FAST_ENV, sb3=True, cases=False,
                                highway_check=False, update="torch"), log=lambda *_: None)
    r = CliRunner().invoke(app, ["endpoints", "--results", str(out), "--no-scripted"])
    assert r.exit_code == 0, r.output
    md = (out / "endpoints.md").read_text()
    assert "| DQN | 2 |" in md and "| SB3 DQN | 2 |" in md  # its model.zip, as evaluated
    sb3 = out / "runs" / "sb3-dqn" / "seed1"
    cached = json.loads((sb3 / "endpoints_batch.json").read_text())["summary"]
    ev = json.loads((sb3 / "eval_batch.json").read_text())["summary"]
    assert [cached[k] for k in ("success_rate", "collision_rate", "avg_reward")] == [
        ev[k] for k in ("success_rate", "collision_rate", "avg_reward")]
    run = out / "runs" / "dqn" / "seed0"
    cached = json.loads((run / "endpoints_batch.json").read_text())
    ev = json.loads((run / "eval_batch.json").read_text())
    for rate in ("success_rate", "collision_rate", "neither_rate"):
        assert cached["summary"][rate] == ev["summary"][rate]
    # another evaluation set on disk than the one played: refused, naming the run
    (run / "endpoints_batch.json").unlink()
    ev["summary"]["success_rate"] += 0.5
    (run / "eval_batch.json").write_text(json.dumps(ev))
    r = CliRunner().invoke(app, ["endpoints", "--results", str(out), "--no-scripted"])
    assert r.exit_code == 2 and "not the same episodes" in r.output and "seed0" in r.output
    r = CliRunner().invoke(app, ["endpoints", "--results", str(tmp_path)])
    assert r.exit_code == 2 and "no protocol.json" in r.output


def test_a_planner_plays_every_episode_of_an_env_on_the_evaluation_set(tmp_path):
    """The VOI's runners count each env's first episode and the planners skip the others; on
    the evaluation set every episode counts: planner-blind merges in each (us101, 3 envs x 2)."""
    from socialdrive.studies.voi.value import scripted_endpoints

    ev = EvalSettings(episodes=6, num_envs=3, env_config=US101)
    s = scripted_endpoints("planner-blind", ev, tmp_path)
    assert s["time_to_merge_n"] == 6 and s["success_rate"] == 1.0
    assert json.loads((tmp_path / "scripted" / "planner-blind.json").read_text())[
        "summary"] == s


def test_the_figure_plots_each_seed_and_scripted_policy_where_they_are():
    """Every learner's seed and every scripted policy where its numbers put it: the dots, the
    mean with scipy's Student-t interval, the scripted rate, the time to merge."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import stats

    from socialdrive.studies.learners.endpoints import draw_endpoints, endpoints_png

    seeds = [_summary(0.90, 0.1, time=2.5), _summary(0.92, 0.08, time=3.0),
             _summary(0.85, 0.1, time=4.0)]
    planner = _summary(0.99, 0.01, 1.5, 40.0) | {"success_rate_lo": 0.98, "success_rate_hi": 0.995}
    fig, axes = plt.subplots(1, 2)
    draw_endpoints(axes, {"DQN": seeds}, {"planner-blind": planner})
    left, right = axes
    dots = [ln for ln in left.get_lines() if ln.get_marker() == "o"]
    assert sorted(dots[0].get_ydata()) == pytest.approx([85.0, 90.0, 92.0])
    mean = next(ln for ln in left.get_lines() if ln.get_gid() == "learner:DQN")
    assert mean.get_ydata()[0] == pytest.approx(100 * np.mean([0.9, 0.92, 0.85]))
    bars = [c for c in left.containers if c.lines[0].get_gid() == "learner:DQN"][0]
    seg = bars.lines[2][0].get_segments()[0]
    lo, hi = stats.t.interval(0.95, 2, loc=np.mean([0.9, 0.92, 0.85]),
                              scale=stats.sem([0.9, 0.92, 0.85]))
    assert sorted(p[1] for p in seg) == pytest.approx([100 * lo, 100 * hi])
    assert next(ln for ln in left.get_lines()
                if ln.get_gid() == "scripted:planner-blind").get_ydata()[0] == pytest.approx(99)
    pts = next(ln for ln in right.get_lines() if ln.get_gid() == "learner:DQN")
    assert list(pts.get_xdata()) == pytest.approx([2.5, 3.0, 4.0])
    assert list(pts.get_ydata()) == pytest.approx([90.0, 92.0, 85.0])
    star = next(ln for ln in right.get_lines() if ln.get_gid() == "scripted:planner-blind")
    assert (star.get_xdata()[0], star.get_ydata()[0]) == pytest.approx((1.5, 99.0))
    # named in the scripted legend, each with its own marker; the learners in theirs
    scripted, learners = right.get_legend(), [a for a in right.artists if a is not right.legend_]
    assert [t.get_text() for t in scripted.get_texts()] == ["planner-blind"]
    assert [t.get_text() for t in learners[0].get_texts()] == ["DQN (3 seeds)"]
    plt.close(fig)
    assert endpoints_png({"DQN": seeds}, {"planner-blind": planner})[:8] == b"\x89PNG\r\n\x1a\n"
