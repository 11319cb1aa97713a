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
    env) to actions of the sim's action space."""

    def __call__(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random actions: (v, w) within the limits, or a random discrete index."""

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray:
        n, c = sim.num_envs, sim.config
        if c.discrete_actions:
            return self.rng.integers(0, len(DISCRETE_ACTIONS), n)
        return np.stack([self.rng.uniform(c.v_min, c.v_max, n), self.rng.uniform(-c.w_max, c.w_max, n)], axis=1)


POLICIES = {"random": RandomPolicy}
