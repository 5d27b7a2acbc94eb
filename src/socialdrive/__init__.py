"""socialdrive: socially-aware lane changes (SVO + Bayesian network intention inference, DQN-YI).

Importing the package registers the Gymnasium environment ``socialdrive/LaneChange-v0``
(cheaply: highway-env is imported only when the environment is made): ``gym.make`` gives the
highway-env env; ``gym.make_vec(ENV_ID, num_envs=N)`` the numpy batch backend (its vector entry
point, `socialdrive.sim.batch.vector_env.vector_entry_point`), ``vectorization_mode="sync"`` or
``"async"`` N highway-env envs.
"""

__version__ = "0.1.0"

from socialdrive.sim.constants import ENV_ID


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="socialdrive.sim.highway.env:LaneChangeEnv",
                 vector_entry_point="socialdrive.sim.batch.vector_env:vector_entry_point")


_register_envs()


def make_vec(num_envs: int, backend: str = "batch", config: dict | None = None,
             seed: int | None = None):
    """`num_envs` lane-change envs as a Gymnasium VectorEnv (see `socialdrive.sim.vector`)."""
    from socialdrive.sim.vector import make_vec as _make_vec

    return _make_vec(num_envs, backend=backend, config=config, seed=seed)


def score(policy, preset: str | None = None, episodes: int = 5000, **kwargs):
    """Any policy (an agent, an SB3 model, or a callable obs -> actions) on the project's
    evaluation episodes, with Table II's endpoints and intervals
    (`socialdrive.runs.external.score`)."""
    from socialdrive.runs.external import score as _score

    return _score(policy, preset, episodes, **kwargs)
