"""``EpisodeRecorder``: the episodes of a collection as they run, in per-slot buffers
written in place every step, handed out as ``Episode`` views when they end."""

from __future__ import annotations

from typing import Any

import numpy as np

from toolkit.dataset.episode import Episode
from toolkit.rollout.driver import Observer
from toolkit.sim import observation
from toolkit.sim.batch import BatchSim


class StateInfos:
    """Per-slot buffers of the state infos (``schema.DECISION_STATE_FIELDS``: pose, area
    searched, coverage, world, alpha, artifacts found) at up to ``rows`` rows each."""

    def __init__(self, sim: BatchSim, rows: int):
        n = sim.num_envs
        self.sim = sim
        self.pose = np.zeros((n, rows, 3), np.float32)
        self.searched_m2 = np.zeros((n, rows), np.float32)
        self.coverage = np.zeros((n, rows), np.float32)
        self.world = np.zeros((n, rows), np.int32)
        self.artifacts_found = np.zeros((n, rows), np.int32)
        s = sim.store
        self._cell_m2 = s.res.astype(np.float64) ** 2
        self._reach = s.reachable_m2.astype(np.float64)

    def record(self, e: np.ndarray, rows: np.ndarray) -> None:
        """The simulator's state of slots ``e`` into their rows ``rows``."""
        sim = self.sim
        at = (e, rows)
        w = sim.world[e]
        area = sim.searched_cells[e] * self._cell_m2[w]
        self.pose[at] = sim.pose[e]
        self.searched_m2[at] = area
        self.coverage[at] = np.where(self._reach[w] > 0, area / np.maximum(self._reach[w], 1e-12), 0.0)
        self.world[at] = w
        self.artifacts_found[at] = sim.artifacts_found[e]

    def rows(self, i: int, n: int, alpha: float) -> dict[str, np.ndarray]:
        """Slot i's first ``n`` rows as infos (views), with the episode's ``alpha``."""
        return {"pose": self.pose[i, :n], "searched_m2": self.searched_m2[i, :n], "coverage": self.coverage[i, :n],
                "world": self.world[i, :n], "alpha": np.full(n, alpha, np.float32),
                "artifacts_found": self.artifacts_found[i, :n]}


class EpisodeRecorder(Observer):
    """Per-slot buffers of the episodes in progress, written in place every step (a
    rollout observer, allocated when the rollout starts); ``episode(slot)`` views a
    finished one. With ``expert``, the policy is (or drives) a ``Labelled`` and its
    labels are kept; with ``guide``, it is a ``GuidedPolicy`` and its guide's values
    are kept."""

    def __init__(self, expert: bool = False, guide: bool = False):
        self.expert, self.guide = expert, guide

    def bind(self, sim: BatchSim, policy) -> None:
        self.guided = policy if self.guide else None
        self.policy = policy.driver if self.guide else policy
        n, t = sim.num_envs, sim.config.max_steps
        self.sim = sim
        self._levels = observation.crop_levels(sim.config.crop_pooling)
        stored = observation.encode({k: v[:1] for k, v in sim.obs.items()}, levels=self._levels)
        self.obs = {k: np.zeros((n, t + 1, *v.shape[1:]), v.dtype) for k, v in stored.items()}
        act_shape = () if sim.config.discrete_actions else (2,)
        self.actions = np.zeros((n, t, *act_shape), np.int64 if sim.config.discrete_actions else np.float32)
        self.rewards = np.zeros((n, t), np.float32)
        self.terminations = np.zeros((n, t), bool)
        self.truncations = np.zeros((n, t), bool)
        self.state = StateInfos(sim, t + 1)
        self.expert_action = np.full((n, t + 1, 2), np.nan, np.float32) if self.expert else None
        self.guide_values = np.full((n, t + 1, observation.GUIDE_DIM), np.nan, np.float32) if self.guide else None
        c = sim.config
        self._limits = (np.array([c.v_min, -c.w_max]), np.array([c.v_max, c.w_max]))

    def _observe(self, obs: dict[str, np.ndarray], e: np.ndarray) -> None:
        """Record row ``sim.t`` (the observation and state) of slots ``e``."""
        sim = self.sim
        rows = (e, sim.t[e])
        observation.encode({k: v[e] for k, v in obs.items()}, self.obs, rows, self._levels)
        self.state.record(e, rows[1])

    def started(self, slots, episodes, obs, sim: BatchSim) -> None:
        # the final observation's stay NaN: the expert and the guide are not asked there
        if self.expert:
            self.expert_action[slots] = np.nan
        if self.guide:
            self.guide_values[slots] = np.nan
        self._observe(obs, slots)

    def stepped(self, t_before, actions, obs, sim: BatchSim) -> None:
        e = np.flatnonzero(sim.active)
        rows = (e, t_before[e])
        a = np.asarray(actions)[e]
        self.actions[rows] = a if sim.config.discrete_actions else np.clip(a, *self._limits)
        self.rewards[rows] = sim.reward[e]
        self.terminations[rows] = sim.terminated[e]
        self.truncations[rows] = sim.truncated[e]
        if self.expert:
            self.expert_action[rows] = self.policy.labels[e]
        if self.guide:
            self.guide_values[rows] = self.guided.values[e]
        self._observe(obs, e)

    def episode(self, i: int, alpha: float, attrs: dict[str, Any]) -> Episode:
        """Slot i's finished episode as views of the buffers (contiguous: slot-major):
        valid until the slot is reset; ``copy_episode`` it to keep it longer."""
        n = int(self.sim.t[i])
        return slot_episode(self, i, n, {
            **self.state.rows(i, n + 1, alpha),
            **({"expert_action": self.expert_action[i, : n + 1]} if self.expert else {}),
            **({"guide": self.guide_values[i, : n + 1]} if self.guide else {}),
        }, attrs)


def slot_episode(recorder, i: int, n: int, infos: dict[str, np.ndarray], attrs: dict[str, Any]) -> Episode:
    """Slot i's episode of ``n`` steps as views of a recorder's buffers (``obs``,
    ``actions``, ``rewards``, ``terminations``, ``truncations``, slot-major), with
    ``infos``."""
    return Episode(observations={k: v[i, : n + 1] for k, v in recorder.obs.items()}, actions=recorder.actions[i, :n],
                   rewards=recorder.rewards[i, :n], terminations=recorder.terminations[i, :n],
                   truncations=recorder.truncations[i, :n], infos=infos, attrs=attrs)


def copy_episode(e: Episode) -> Episode:
    return Episode({k: v.copy() for k, v in e.observations.items()}, e.actions.copy(), e.rewards.copy(),
                   e.terminations.copy(), e.truncations.copy(), {k: v.copy() for k, v in e.infos.items()},
                   dict(e.attrs))
