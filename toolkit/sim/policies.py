"""Policies that drive a ``BatchSim``: anything with ``__call__(obs, sim) -> actions``.

The frontier planners and trained networks (later issues) implement the same call, so
rollouts, evaluation and rendering treat every method alike.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from toolkit.sim.batch import BatchSim
from toolkit.sim.constants import DISCRETE_ACTIONS


class Policy(Protocol):
    """Maps the current observations (and the sim, for planners that keep state per
    env) to actions of the sim's action space. An env whose ``sim.t`` is 0 has just
    begun an episode. ``episode_info(env_ids)``, asked right after a step in which
    those envs finished, gives per-episode figures: alpha (NaN where it has none),
    decisions (planning decisions taken), exhausted (ran out of candidates)."""

    def __call__(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray: ...

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]: ...


class RandomPolicy:
    """Uniform random actions: (v, w) within the limits, or a random discrete index."""

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray:
        n, c = sim.num_envs, sim.config
        if c.discrete_actions:
            return self.rng.integers(0, len(DISCRETE_ACTIONS), n)
        return np.stack([self.rng.uniform(c.v_min, c.v_max, n), self.rng.uniform(-c.w_max, c.w_max, n)], axis=1)

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        n = len(env_ids)
        return {"alpha": np.full(n, np.nan), "decisions": np.zeros(n, np.int64), "exhausted": np.zeros(n, bool)}


def make_policy(method: str, sim: BatchSim, alpha_range=(0.5, 0.5), seed: int = 0, frontier_config=None) -> Policy:
    """The policy called ``method`` (``random`` or a frontier method) for ``sim``."""
    if method == "random":
        return RandomPolicy(seed)
    from toolkit.frontier.policy import FrontierPolicy  # the frontier builds on the sim, not the reverse

    return FrontierPolicy(sim, method, alpha_range, frontier_config, seed)


def method_names() -> list[str]:
    from toolkit.frontier.policy import METHODS

    return [*METHODS, "random"]
