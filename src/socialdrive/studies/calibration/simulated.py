"""The follower measurement of :mod:`socialdrive.studies.calibration.followers` on simulated
highway-env episodes (``socialdrive ngsim followers --sim-episodes N [--sim-config JSON]``): the
new follower of the AV's lane change, measured on the episode's frame log as on NGSIM's.  With a
stream (``tv_count`` > 1) the new follower is whichever TV the AV cuts in front of
(`followers.new_follower`: the nearest vehicle behind the AV in its new lane at the lane-change
frame), and ``label`` is that TV's intention; an episode whose new follower is the FV, or no
vehicle, is not measured."""

from __future__ import annotations


def simulated_table(others: list[tuple[str, object, str]]):
    """followers_sim.csv of several configs: a ``config`` column (the label) first."""
    import pandas as pd

    parts = [t.assign(config=label) for label, t, _ in others]
    sim = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    return sim[["config", *[c for c in sim.columns if c != "config"]]]


def check_policy(policy: str) -> None:
    """Validate the scripted policy's name before any episode runs."""
    from socialdrive.sim.highway.policies import make_policy

    make_policy(policy)


def simulated_followers(episodes: int, policy: str, seed: int, config: dict | None = None):
    """The follower measurement on highway-env episodes of ``config`` (overrides; None: the
    default config)."""
    import pandas as pd

    from socialdrive.sim.constants import VEHICLE_LENGTH
    from socialdrive.sim.episodes import run_episode
    from socialdrive.sim.highway.interactions import highway_env_factory
    from socialdrive.sim.highway.policies import make_policy
    from socialdrive.sim.interactions import lane_change_frame
    from socialdrive.studies.calibration.followers import measure_log, new_follower

    make_policy(policy)  # validates the name first
    env = highway_env_factory(config or {})
    rows = []
    for s in range(seed, seed + episodes):
        run_episode(env, make_policy(policy, seed=s), seed=s)
        log = pd.DataFrame(env.unwrapped.frame_log())
        lc = lane_change_frame(log["av_lane"].to_numpy())
        j = None if lc is None else new_follower(log, lc)  # the TV the AV cuts in front of
        m = None if j is None else measure_log(log, lc, VEHICLE_LENGTH, tv=j)
        if m is not None:
            label = env.unwrapped.tv_intentions[j]  # the follower's, not TV 0's
            rows.append({"seed": s, "label": label, "lc_frame": lc, **m})
    return pd.DataFrame(rows, columns=list(SIM_COLUMNS))


#: Columns of followers_sim.csv (after ``config`` when there are several configs).
SIM_COLUMNS: tuple[str, ...] = (
    "seed", "label", "lc_frame", "ego_v_mps", "follower_v_mps", "gap_m", "time_gap_s", "dv_mps",
    "a_ref_mps2", "a_min_mps2", "a_min_raw_mps2", "a_min_dv_mps2", "onset", "onset_delay_s",
    "onset_from_initiation_s",
)
