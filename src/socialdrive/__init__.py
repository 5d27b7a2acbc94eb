"""socialdrive: socially-aware lane changes (SVO + Bayesian network intention inference, DQN-YI).

Importing the package registers the Gymnasium environment ``socialdrive/LaneChange-v0``
(cheaply: highway-env is imported only when the environment is made).
"""

__version__ = "0.1.0"

ENV_ID = "socialdrive/LaneChange-v0"


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="socialdrive.sim.env:LaneChangeEnv")


_register_envs()
