"""The protocol every method's policy implements, and the simplest policy, random.

A policy drives all envs of a ``BatchSim`` at once:

- ``begin_episodes(env_ids, streams)``: those envs have just started new episodes;
  ``streams`` (uint64, one per env id) are the SplitMix64 states of each episode's own
  policy stream (``toolkit.sim.rng.POLICY_STREAM``): per-episode draws (an alpha, random
  actions) come from them, so an episode does not depend on its slot or batch size.
- ``act(obs, sim) -> actions``: actions for every env in the sim's action space
  (float (N, 2) of (v, w), or int (N,) indices with discrete actions); envs with
  ``sim.active`` False are ignored.
- ``episode_info(env_ids)``: figures of episodes that just ended, asked before those
  envs begin again: ``EPISODE_INFO`` fields (alpha, NaN without one; planning
  decisions; whether the method ran out of goals) and, where a method has it,
  ``map_complete`` (it ran out of goals because its map holds no frontier, the paper's
  stopping rule of map frontier; False where not given) and ``agreement`` (a learned
  frontier selector: the share of its decisions that took the planner's own choice;
  NaN where not given).
- ``overlays(env, sim)``: what a renderer should draw for one env (a planner's path
  and waypoint), empty for methods with nothing to show.

The rollout driver (``toolkit.rollout``) is the one loop that calls these.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from toolkit.sim.batch import BatchSim
from toolkit.sim.constants import DISCRETE_ACTIONS
from toolkit.sim.render import Overlay
from toolkit.sim.rng import fill_uniform

#: Per-episode figures every policy reports (columns of episodes.csv).
EPISODE_INFO = ("alpha", "decisions", "exhausted")
#: Per-episode figures a policy may report, and their value where it does not.
OPTIONAL_EPISODE_INFO = {"map_complete": False, "agreement": float("nan")}


class Policy(Protocol):
    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None: ...

    def act(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray: ...

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]: ...

    def overlays(self, env: int, sim: BatchSim) -> list[Overlay]: ...


class BasePolicy:
    """Defaults for policies without per-episode state, figures or drawings."""

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        pass

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        n = len(env_ids)
        return {"alpha": np.full(n, np.nan), "decisions": np.zeros(n, np.int64), "exhausted": np.zeros(n, bool)}

    def overlays(self, env: int, sim: BatchSim) -> list[Overlay]:
        return []


class RandomPolicy(BasePolicy):
    """Uniform random actions: (v, w) within the limits, or a uniform discrete index,
    each env drawing from its episode's stream."""

    def __init__(self, sim: BatchSim):
        self.rng = np.zeros(sim.num_envs, np.uint64)
        self._u = np.zeros((sim.num_envs, 2))
        self._rows = np.arange(sim.num_envs, dtype=np.int64)
        c = sim.config
        self._lo = np.array([c.v_min, -c.w_max])
        self._span = np.array([c.v_max - c.v_min, 2 * c.w_max])

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        self.rng[env_ids] = streams

    def act(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray:
        fill_uniform(self.rng, self._rows, self._u)
        if sim.config.discrete_actions:
            return np.minimum((self._u[:, 0] * len(DISCRETE_ACTIONS)).astype(np.int64), len(DISCRETE_ACTIONS) - 1)
        return self._lo + self._u * self._span


class Labelled(BasePolicy):
    """``driver`` drives; ``expert`` is asked too at every step, and ``labels`` holds
    what it would have done (float32 (N, 2) of (v, w)): the DAgger labels of
    ``collect --expert``. Episode figures are the driver's."""

    def __init__(self, driver: Policy, expert: Policy, num_envs: int):
        self.driver, self.expert = driver, expert
        self.labels = np.zeros((num_envs, 2), np.float32)

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        self.driver.begin_episodes(env_ids, streams)
        self.expert.begin_episodes(env_ids, streams)

    def act(self, obs: dict[str, np.ndarray], sim: BatchSim) -> np.ndarray:
        actions = self.driver.act(obs, sim)
        expert = np.asarray(self.expert.act(obs, sim))
        # discrete experts give indices: label with the (v, w) they stand for
        self.labels[:] = DISCRETE_ACTIONS[expert] if expert.ndim == 1 else expert
        return actions

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        return self.driver.episode_info(env_ids)

    def overlays(self, env: int, sim: BatchSim) -> list[Overlay]:
        return self.expert.overlays(env, sim)


def build_random(sim: BatchSim, cfg) -> RandomPolicy:
    """The ``random`` method (the method registry's builder)."""
    return RandomPolicy(sim)
