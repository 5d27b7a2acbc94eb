"""Wall time of whole episodes with P(yield) computed at every step, on either backend.

Each step: the policy acts, the vector env steps (SAME_STEP autoreset), then the intention
features of every env (`features.interaction.step_features` on `interaction_state()`) and the
posterior (`intent.posterior.posterior_yield`) in one call for the whole batch.
"""

from __future__ import annotations

import time

import numpy as np

from socialdrive.features.interaction import FEATURES, step_features
from socialdrive.intent.model import IntentModel, fit_model
from socialdrive.intent.posterior import posterior_yield
from socialdrive.sim.batch.policies import make_batch_policy
from socialdrive.sim.constants import INTERACTION_KEYS
from socialdrive.sim.highway.policies import make_policy
from socialdrive.sim.vector import make_vec


def _paper_inputs(state):
    """The step_features inputs of an interaction state (its RES inputs left out)."""
    return (state[k] for k in INTERACTION_KEYS)


def fit_timing_model(episodes: int = 200, seed: int = 0) -> IntentModel:
    """A model fitted on per-step features of batch episodes under `random` (for timing only)."""
    env = make_vec(episodes, backend="batch", seed=seed)
    env.reset()
    act = make_batch_policy("random", seed=seed)
    feats: dict[str, list] = {k: [] for k in FEATURES}
    labels = []
    for _ in range(20):
        env.step(act(env.sim))
        f = step_features(*_paper_inputs(env.interaction_state()))
        for k in FEATURES:
            feats[k].append(f[k])
        labels.append(env.sim.intention == "yielding")
    return fit_model({k: np.concatenate(v) for k, v in feats.items()},
                     np.concatenate(labels).astype(int))


def _policy(env, backend: str, name: str, seed: int):
    if backend == "batch":
        act = make_batch_policy(name, seed=np.random.SeedSequence([seed, 1]))
        return lambda: act(env.sim)
    policies = [make_policy(name, seed=np.random.SeedSequence([seed, 1, i])) for i in range(env.num_envs)]
    return lambda: np.array([p(e.unwrapped) for p, e in zip(policies, env.envs, strict=True)])


def time_episodes(backend: str, policy: str, episodes: int, num_envs: int, model: IntentModel,
                  seed: int = 0) -> dict[str, float]:
    """Seconds to finish `episodes` episodes (num_envs at a time) with P(yield) at every step."""
    env = make_vec(num_envs, backend=backend, seed=seed)
    env.reset()
    act = _policy(env, backend, policy, seed)
    done = steps = 0
    start = time.perf_counter()
    while done < episodes:
        _, _, term, trunc, _ = env.step(act())
        p = posterior_yield(model, step_features(*_paper_inputs(env.interaction_state())))
        assert p.shape == (num_envs,)
        done += int(np.count_nonzero(term | trunc))
        steps += num_envs
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "episodes": done, "env_steps": steps}
