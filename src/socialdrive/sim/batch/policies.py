"""The scripted policies (`socialdrive.sim.policies`) on the batch simulator's state arrays."""

from __future__ import annotations

from collections.abc import Callable

from socialdrive.sim.config import YIELDING
from socialdrive.sim.policies import PolicyState, passer_model, policy_kernel


def policy_state(sim) -> PolicyState:
    """The `BatchSimulator`'s state as the policies read it (views, no copies; the TVs' true
    intentions from the simulator's `intentions` array, shape (N, k))."""
    s = sim.state
    return PolicyState(x=s.x, v=s.v, target_lane=s.target_lane, start_lane=sim.start_lane,
                       tv_yields=sim.intentions == YIELDING, passer=passer_model(sim.config),
                       lane_end=sim.config["av_lane_end"])


def make_batch_policy(name: str, seed=None) -> Callable:
    """The scripted policy `name` over N envs: policy(simulator, obs=None) -> actions (N,)."""
    kernel = policy_kernel(name, seed)

    def policy(sim, obs=None):
        return kernel(policy_state(sim))

    return policy
