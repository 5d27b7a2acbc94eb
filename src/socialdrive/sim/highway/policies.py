"""The scripted policies (`socialdrive.sim.policies`) on one highway-env env."""

from __future__ import annotations

from collections.abc import Callable

from socialdrive.sim.highway.arrays import policy_state
from socialdrive.sim.policies import policy_kernel


def make_policy(name: str, seed=None) -> Callable:
    """The scripted policy `name` for one `LaneChangeEnv`: policy(env, obs=None) -> int
    (ValueError naming the allowed ones for an unknown name).  `random` draws from its own
    generator `default_rng(seed)`."""
    kernel = policy_kernel(name, seed)

    def policy(env, obs=None) -> int:
        return int(kernel(policy_state(env))[0])

    return policy
