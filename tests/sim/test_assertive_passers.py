"""Assertive passers (`tv_passer_max_decel`): the trusting `merge` rule loses its safety net.

Today every TV, yielding or passing, brakes with IDM's full authority once the AV is in its lane,
so trusting any TV to brake is safe.  With passing TVs bounded at 2 m/s^2 the `merge` policy's
collisions with passers rise clearly above the default's, while the yielders' episodes are the
very same (docs/tv-models.md, "Braking bounds and assertive passers").  Measured at 2000 episodes (seed 0):
passers 0.0 % [0.0, 0.3] -> 6.7 % [5.4, 8.3]; yielders 1.0 % [0.5, 2.0] both.  A passer that
also follows the cut-in AV only `tv_reaction_time` late (`tv_passer_delayed_leader`): 10.6 %
[8.9, 12.5].
"""

from __future__ import annotations

import numpy as np
import pytest

from socialdrive.intervals import wilson
from socialdrive.sim.batch.episodes import run_batch_episodes

EPISODES = 2000  # about 1 s each on the batch backend


def _by_intention(config):
    outcomes = run_batch_episodes("merge", EPISODES, config=config, seed=0)
    return {who: [o for o in outcomes if o.tv_intention == who] for who in ("yielding", "passing")}


def _collisions(group):
    k = sum(bool(o.crashed) for o in group)
    return k / len(group), wilson(k, len(group))


def test_bounded_passers_make_trusting_merge_collide():
    default = _by_intention({})
    bounded = _by_intention({"tv_passer_max_decel": 2.0})
    _, (_, hi_default) = _collisions(default["passing"])
    rate, (lo_bounded, _) = _collisions(bounded["passing"])
    assert lo_bounded > hi_default, (rate, hi_default)  # intervals apart: clearly above
    assert rate > 0.03
    # yielders unchanged: the same scenarios (same seed), the same outcomes episode by episode
    assert len(default["yielding"]) == len(bounded["yielding"]) > 0
    for a, b in zip(default["yielding"], bounded["yielding"], strict=True):
        assert (a.crashed, a.success, a.episode_return) == (b.crashed, b.success, b.episode_return)


def test_passers_reacting_late_collide_more():
    """The reaction delay toward the cut-in AV adds collisions on top of the bound; yielders same."""
    bounded = _by_intention({"tv_passer_max_decel": 2.0})
    late = _by_intention({"tv_passer_max_decel": 2.0, "tv_passer_delayed_leader": True})
    _, (_, hi_bounded) = _collisions(bounded["passing"])
    rate, (lo_late, _) = _collisions(late["passing"])
    assert lo_late > hi_bounded, (rate, hi_bounded)
    for a, b in zip(bounded["yielding"], late["yielding"], strict=True):
        assert (a.crashed, a.success, a.episode_return) == (b.crashed, b.success, b.episode_return)


def test_tv_max_decel_bounds_every_tvs_braking_on_both_backends():
    """`tv_max_decel` = 2: no TV, yielder or passer, brakes harder than 2 m/s^2 on either
    backend (its car following behind the cut-in AV included), where without it they brake up
    to IDM's 6; the bound binds (some frame at -2)."""
    import gymnasium as gym

    from socialdrive.sim.batch.episodes import run_batch_episodes
    from socialdrive.sim.constants import ENV_ID, TV
    from socialdrive.sim.episodes import run_episode
    from socialdrive.sim.highway.policies import make_policy

    def highway_min_acc(config):
        env = gym.make(ENV_ID, config=config)
        lows = []
        for seed in range(8):  # a crashed vehicle brakes at -speed (highway-env): not counted
            if not run_episode(env, make_policy("merge"), seed=seed).crashed:
                lows += [row["tv_acc"] for row in env.unwrapped.frame_log()]
        assert len(lows) > 400
        return min(lows)

    assert highway_min_acc({}) < -4.0
    assert highway_min_acc({"tv_max_decel": 2.0}) == pytest.approx(-2.0, abs=1e-9)
    from socialdrive.sim.batch.policies import make_batch_policy

    merge, lows = make_batch_policy("merge"), []

    def recording_merge(venv):
        s = venv.sim.state
        lows.append(np.where(s.crashed[:, TV:], 0.0, s.acc[:, TV:]).min())
        return merge(venv.sim)

    run_batch_episodes(recording_merge, 200, config={"tv_max_decel": 2.0, "tv_count": 2}, seed=0)
    assert min(lows) == pytest.approx(-2.0, abs=1e-9)
