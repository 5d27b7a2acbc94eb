"""Case studies on the new presets: the scene-selection rule, the multi-TV
plot and the GIF.

The references are independent of `case_studies`: the selection is replayed on a bare
`LaneChangeEnv` (gym.make, no vector env, no wrapper), the new follower is found again from the
frame log (the first frame with the AV in another lane and within 1 m of its centre; the TV
nearest behind it then), and each TV's hidden intention is read from its own driver parameters.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

import socialdrive  # noqa: F401  (registers the environment)
from socialdrive.sim.constants import ENV_ID
from socialdrive.studies.learners import case_studies as cs

SHORT = {"duration": 4}  # 41 simulation frames: every lane change below is done by 3.1 s
#: on `dense` with `Gap`, the seeds 5, 6, 7 after the base have their new follower TV 1, TV 1,
#: TV 1, and TV 0 yielding in 6 and 7 but passing in 5: a rule that looked at TV 0 would pick
#: another yielding seed (asserted below, so the test knows it can tell the rules apart)
BASE = cs.SCENE_SEED_BASE + 5
DENSE_VEHICLES = 6  # the dense observation's vehicles (AV, FV, 4 TVs), 4 features each


class Gap:
    """A stand-in agent that reads only the Kinematics rows of its observation (x, y, vx, vy,
    normalised by 200 m and 12 m): LANE_LEFT when no vehicle of the lane to its left is within
    20 m behind or 8 m ahead, else SLOWER. The gap it takes differs from seed to seed."""

    def __init__(self, vehicles: int = DENSE_VEHICLES) -> None:
        self.vehicles = vehicles

    def act(self, obs, deterministic=True):
        rows = np.asarray(obs, dtype=float).reshape(-1)[: 4 * self.vehicles].reshape(-1, 4)[1:]
        x, y = 200.0 * rows[:, 0], 12.0 * rows[:, 1]
        present = np.abs(rows).sum(axis=1) > 0
        blocked = (present & (y < -2) & (y > -6) & (x > -20) & (x < 8)).any()
        return np.array([4 if blocked else 0])


def _replay(seed: int) -> tuple[int | None, list[str]]:
    """The bare env, `Gap` on its raw observation: the new follower by the frame log, and every
    TV's hidden intention from its driver parameters."""
    env = gym.make(ENV_ID, config={"preset": "dense", **SHORT})
    try:
        obs, _ = env.reset(seed=seed)
        base = env.unwrapped
        intentions = [tv.params.intention for tv in base.tvs]
        agent, done = Gap(), False
        while not done:
            obs, _, terminated, truncated, _ = env.step(int(agent.act(obs)[0]))
            done = terminated or truncated
        log = base.frame_log()
    finally:
        env.close()
    start = log[0]["av_lane"]
    roles = ["tv"] + [f"tv{j}" for j in range(1, len(intentions))]
    for row in log:
        if row["av_lane"] != start and abs(row["av_y"] - 4.0 * row["av_lane"]) < 1.0:
            behind = [(row[f"{r}_x"], j) for j, r in enumerate(roles) if row[f"{r}_x"] < row["av_x"]]
            return (max(behind)[1] if behind else None), intentions
    return None, intentions


def test_scene_seeds_follow_the_rule_replayed_on_the_bare_env():
    seeds = cs.select_scenes(Gap(), "DQN", "dense", seed_base=BASE, max_seeds=10, config=SHORT)
    assert set(seeds) == {"yielding", "passing"}
    replayed = {}
    for seed in range(BASE, max(seeds.values()) + 1):
        follower, intentions = _replay(seed)
        replayed[seed] = intentions[0 if follower is None else follower]
        if follower is not None and follower != 0 and intentions[follower] != intentions[0]:
            replayed.setdefault("discriminating", seed)
    assert "discriminating" in replayed  # some scanned seed's follower is not TV 0's intention
    for scene, seed in seeds.items():
        assert replayed[seed] == scene, (scene, seed)
        assert all(replayed[s] != scene for s in range(BASE, seed)), (scene, seed)


def test_multi_tv_plot_and_a_gif_of_every_simulation_frame(tmp_path):
    seed = BASE + 1  # TV 0 yields and goes by; TV 1 passes and is the new follower
    gif, png = tmp_path / "scene.gif", tmp_path / "scene.png"
    case = cs.run_case(Gap(), "DQN-YI", "dense", seed=seed, video=gif, config=SHORT)
    follower, intentions = _replay(seed)
    assert case["follower"] == follower == 1 and list(case["tv_intentions"]) == intentions
    # the GIF: one frame per simulation frame (5 per decision at 10 Hz / 2 Hz, and the reset's)
    with Image.open(gif) as im:
        n = im.n_frames
        im.seek(n // 2)
        middle = np.asarray(im.convert("RGB"))
    assert n == 5 * len(case["actions"]) + 1 == len(case["frames"])
    assert middle.std() > 10.0  # not blank
    # the plot: every TV with its intention, the new follower and leader named; P(yield) of
    # each of the 4 TVs at every frame and as DQN-YI saw it
    fig = cs.case_figure(case, "test")
    try:
        legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert legend[:2] == ["AV", "FV"]
        assert legend[2:] == [f"TV {j} ({intentions[j]})" + (", new follower" if j == follower
                                                              else "")
                              + (", new leader" if j == cs.new_leader(case) else "")
                              for j in range(4)]
        assert cs.new_leader(case) == 0  # TV 0 went by, the AV merged between TV 0 and TV 1
        p_lines = [t.get_text() for t in fig.axes[5].get_legend().get_texts()]
        assert p_lines == ([f"TV {j}, every frame" for j in range(4)]
                           + [f"TV {j}, seen at the policy's decisions" for j in range(4)])
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    # what DQN-YI saw at each decision after the first is the per-frame posterior of that TV
    t = case["frames"].t.to_numpy()
    for when, seen in case["seen_p_yield"][1:]:
        i = int(np.argmin(np.abs(t - when)))
        want = [case["frames"][f"{r}_p_yield"].iloc[i] for r in cs.tv_roles(4)]
        assert np.allclose(seen, want, atol=1e-5), when
    cs.plot_case(case, png, "test")
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] > 500 and im.size[1] > 1000


def test_with_aligned_inputs_the_p_yield_seen_is_each_tvs_by_its_row():
    """DQN-YI-aligned sees a (flag, P(yield)) pair per Kinematics row, rows in distance order:
    the case's P(yield) seen by TV j at each decision after the first is TV j's per-frame
    posterior (the row showing it decoded), not the observation's last k numbers."""
    case = cs.run_case(Gap(), "DQN-YI-aligned", "dense", seed=BASE + 1, config=SHORT)
    t = case["frames"].t.to_numpy()
    assert case["sees_p_yield"] and len(case["seen_p_yield"]) > 3
    for when, seen in case["seen_p_yield"][1:]:
        i = int(np.argmin(np.abs(t - when)))
        want = [case["frames"][f"{r}_p_yield"].iloc[i] for r in cs.tv_roles(4)]
        assert np.allclose(seen, want, atol=1e-5), (when, seen, want)


def test_the_belief_methods_plot_names_the_filter_as_its_input_and_the_network_beside_it():
    """DQN-YI-belief-aligned sees the belief filter: its dots start at the prior (the preset's
    p_yield, before any evidence), and the plot labels them as the filter's and the per-frame
    curves (the network, drawn beside) as the network's."""
    from socialdrive.intent import load_default_model
    from socialdrive.sim.config import make_config

    case = cs.run_case(Gap(), "DQN-YI-belief-aligned", "dense", seed=BASE + 1, config=SHORT,
                       display_model=load_default_model("sim"))
    prior = make_config({"preset": "dense"})["p_yield"]
    t0, seen0 = case["seen_p_yield"][0]
    assert t0 == 0.0 and np.allclose(seen0, prior)
    fig = cs.case_figure(case, "test")
    try:
        labels = [t.get_text() for t in fig.axes[5].get_legend().get_texts()]
        assert labels == ([f"TV {j}, network, every frame" for j in range(4)]
                          + [f"TV {j}, belief filter at the policy's decisions"
                             for j in range(4)])
        assert fig.axes[5].get_ylabel() == "P(yield)\n(input: the belief filter's)"
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_a_tvs_value_is_read_back_from_the_row_showing_it_by_hand():
    """`values_of_rows` inverts `align_to_rows`: TV 1 in row 2, TV 0 in row 4, TV 2 in no row
    (nan); the AV, the FV, the lane end and an empty row carry no TV."""
    from socialdrive.agents.observations import align_to_rows, values_of_rows
    from socialdrive.sim.observation import OBSTACLE_ROW

    shown = np.array([[0, OBSTACLE_ROW, 3, 1, 2, -1]])
    pairs = align_to_rows(np.array([[0.25, 0.75, 0.5]]), shown)
    got = values_of_rows(pairs, shown, 3)
    assert got[0, :2].tolist() == [0.25, 0.75] and np.isnan(got[0, 2])


def test_a_preset_that_fixes_the_intention_is_refused_by_name():
    with pytest.raises(ValueError, match="paper-case-2.*fixes every TV's intention"):
        cs.check_case_preset("paper-case-2")
    with pytest.raises(ValueError, match="nope"):
        cs.check_case_preset("nope")
    cs.check_case_preset("dense")


def test_reproduce_on_a_preset_draws_its_cases_with_dqn_yi_and_dqn(tmp_path, intent_model_path,
                                                                  monkeypatch):
    """`reproduce` on `interactive` (one TV: the case TV is TV 0 whatever the policy does)
    writes the two scenes of both seed-0 policies into `cases/`, instead of skipping. (The
    figure is tested above; here a stand-in writes it, 1 s per figure saved.)"""
    import json

    from socialdrive.studies.learners.reproduce import ReproduceSettings, reproduce

    drawn = []
    monkeypatch.setattr(cs, "plot_case", lambda case, path, title: (
        drawn.append((case["method"], case["seed"])), path.write_bytes(b"png"))[1])

    config = {"preset": "interactive", **SHORT}
    s = ReproduceSettings(out=tmp_path, methods=("DQN", "DQN-YI"), seeds=1, train_episodes=1,
                          num_envs=1, eval_episodes=1, eval_num_envs=1, jobs=1,
                          checkpoint_every=1,
                          sb3=False, highway_check=False, model=str(intent_model_path),
                          env_config=config)
    cases = reproduce(s, log=lambda *_: None)["cases"]
    assert cases["preset"] == "interactive" and cases["env_config"] == config
    assert sorted(p.name for p in (tmp_path / "cases").iterdir()) == sorted(
        [f"{scene}_{m}.{ext}" for scene in ("yielding", "passing") for m in ("dqn-yi", "dqn")
         for ext in ("gif", "png")] + ["cases.json"])
    assert json.loads((tmp_path / "cases" / "cases.json").read_text())["seeds"] == cases["seeds"]
    # the rule on one TV: the first seeds from the base whose TV 0 yields / passes, by reset alone
    env = gym.make(ENV_ID, config=config)
    try:
        first: dict[str, int] = {}
        for seed in range(cs.SCENE_SEED_BASE, cs.SCENE_SEED_BASE + 50):
            env.reset(seed=seed)
            first.setdefault(env.unwrapped.tvs[0].params.intention, seed)
    finally:
        env.close()
    assert cases["seeds"] == {scene: first[scene] for scene in ("yielding", "passing")}
    by = {(e["scene"], e["method"]): e for e in cases["episodes"]}
    assert set(by) == {(sc, m) for sc in ("yielding", "passing") for m in ("DQN-YI", "DQN")}
    for scene in ("yielding", "passing"):  # the same scene for both: the same hidden intention
        assert by[(scene, "DQN-YI")]["tv_intentions"] == by[(scene, "DQN")]["tv_intentions"] == [scene]
        assert by[(scene, "DQN-YI")]["seed"] == by[(scene, "DQN")]["seed"]
    assert sorted(drawn) == sorted((m, cases["seeds"][sc]) for sc in cases["seeds"]
                                   for m in ("DQN-YI", "DQN"))


def test_cases_cli_default_draws_seed_0_of_each_case_method_the_folder_holds(tmp_path,
                                                                           monkeypatch):
    """With --preset P and no --policy: seed 0 of DQN-YI-aligned, DQN-YI-belief-aligned and
    DQN of results/P/runs (a us101 folder, no plain DQN-YI), in that order; a method folder
    without its seed 0 policy is named."""
    from typer.testing import CliRunner

    from socialdrive.agents.methods import get_method, make_agent
    from socialdrive.cli import app
    from socialdrive.runs.envs import make_method_env

    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "results" / "us101" / "runs"
    (runs / "dqn-yi-aligned").mkdir(parents=True)
    r = CliRunner().invoke(app, ["cases", "--preset", "us101", "--out", "o"])
    assert r.exit_code == 2 and "dqn-yi-aligned/seed0/policy.pt: no such file" in r.output
    for method in ("DQN", "DQN-YI-belief-aligned", "DQN-YI-aligned", "DQN-oracle-aligned"):
        m = get_method(method)
        probe = make_method_env(m, 1, "batch", {"preset": "us101"})
        agent = make_agent(m, probe.single_observation_space.shape, 5, seed=0)
        probe.close()
        (runs / cs.method_slug(method) / "seed0").mkdir(parents=True, exist_ok=True)
        agent.save(runs / cs.method_slug(method) / "seed0" / "policy.pt")
    drawn = []
    monkeypatch.setattr(cs, "write_preset_cases", lambda policies, preset, out, **kw: (
        drawn.extend((p.method, p.label) for p in policies), {"seeds": {}})[1])
    r = CliRunner().invoke(app, ["cases", "--preset", "us101", "--out", "o"])
    assert r.exit_code == 0, r.output
    assert drawn == [("DQN-YI-aligned", "DQN-YI-aligned (seed 0)"),
                     ("DQN-YI-belief-aligned", "DQN-YI-belief-aligned (seed 0)"),
                     ("DQN", "DQN (seed 0)")]


@pytest.mark.parametrize("args,needle", [
    (["--preset", "nope"], "unknown preset 'nope'"),
    (["--preset", "paper-case-1"], "fixes every TV's intention"),
    (["--preset", "dense", "--policy", "a.pt", "--method", "DQN", "--method", "DQN-YI"],
     "--method given 2 times for 1 --policy"),
    (["--preset", "dense", "--method", "DQN-XL", "--policy", "a.pt"], "DQN-XL"),
    (["--preset", "dense"], "results/dense/runs: no runs of DQN-YI, DQN-YI-aligned"),
    (["--policy", "a.pt", "--policy", "b.pt"], "the paper's case studies"),
])
def test_cases_cli_bad_input_exits_2_naming_it(tmp_path, monkeypatch, args, needle):
    from typer.testing import CliRunner

    from socialdrive.cli import app

    monkeypatch.chdir(tmp_path)  # the default policies are relative to the working folder
    r = CliRunner().invoke(app, ["cases", *args, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert needle in r.output and "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


def test_the_p_yield_line_starts_at_what_the_policy_saw_at_the_reset():
    """The case plot's per-frame P(yield) at t = 0 is the value the policy saw there (its
    observation at the reset, no displacement yet), not the recording's forward difference:
    the dot at t = 0 sits on the line (paper-case-1, the packaged DQN-YI seed 0 policy)."""
    from socialdrive.agents.methods import load_agent
    from socialdrive.studies.learners.case_studies import run_case

    root = __import__("pathlib").Path(__file__).resolve().parents[3]
    agent = load_agent(root / "results" / "runs" / "dqn-yi" / "seed0" / "policy.pt")
    case = run_case(agent, "DQN-YI", "paper-case-1")
    (t0, seen), (t1, seen1) = case["seen_p_yield"][:2]
    frames = case["frames"]
    assert t0 == 0.0 and abs(float(frames.p_yield.iloc[0]) - seen[0]) < 1e-6
    at = int((frames.t - t1).abs().idxmin())
    assert abs(float(frames.p_yield.iloc[at]) - seen1[0]) < 1e-6
    assert abs(frames.p_yield.iloc[0] - frames.p_yield.iloc[1]) > 0.01  # (the two conventions)
