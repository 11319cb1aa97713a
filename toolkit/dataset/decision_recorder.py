"""``DecisionRecorder``: the episodes of a decision collection (``collect --decisions``)
as they run, one row per planning decision, handed out as ``Episode`` views when they
end.

The policy is a decision source (``toolkit.rl.selector_method.SelectorPolicy``): each
``act`` leaves ``decided`` (the envs that chose at that step) and ``picks``, its
driver's ``last`` decisions and ``last_global`` features, and ``observe_final`` lays
open the decision at an episode's last state. Row i of an episode holds the decision
taken at simulator step ``step[i]`` (every ``interval`` steps from the first): the
candidates, mask and decision features it was taken on, the choice (the action), the
planner's own choice, the state then, and the reward summed over the steps up to the
next decision or the episode's end. The final row (N + 1 observations for N decisions)
is the decision at the episode's last state, not taken.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from toolkit.dataset.episode import Episode
from toolkit.dataset.recorder import StateInfos, slot_episode
from toolkit.frontier.decision import CANDIDATES, DECISION, MASK
from toolkit.rollout.driver import Observer
from toolkit.sim.batch import BatchSim


class DecisionRecorder(Observer):
    """Per-slot buffers of decision episodes in progress (a rollout observer; the module
    doc)."""

    def bind(self, sim: BatchSim, policy) -> None:
        self.sim, self.policy = sim, policy
        sel = policy.selector
        driver = policy.driver
        n, k = sim.num_envs, sel.candidates
        rows = -(-sim.config.max_steps // sel.interval) + 1
        self.interval = sel.interval
        f, g = driver.last.feats.shape[-1], driver.last_global.shape[-1]
        self.obs = {CANDIDATES: np.zeros((n, rows, k, f), np.float32), MASK: np.zeros((n, rows, k), np.float32),
                    DECISION: np.zeros((n, rows, g), np.float32)}
        self.actions = np.zeros((n, rows - 1), np.int64)
        self.rewards = np.zeros((n, rows - 1), np.float32)
        self.terminations = np.zeros((n, rows - 1), bool)
        self.truncations = np.zeros((n, rows - 1), bool)
        self.planner_choice = np.zeros((n, rows), np.int64)
        self.step = np.zeros((n, rows), np.int32)
        self.state = StateInfos(sim, rows)
        self.row = np.zeros(n, np.int64)
        """The row of each slot's decision in progress."""

    def _state(self, e: np.ndarray, rows: np.ndarray) -> None:
        """The simulator's step and state of slots ``e`` into their rows ``rows``."""
        self.step[e, rows] = self.sim.t[e]
        self.state.record(e, rows)

    def _decision(self, e: np.ndarray, rows: np.ndarray) -> None:
        """The driver's last decisions of slots ``e`` into their rows ``rows``."""
        driver = self.policy.driver
        at = (e, rows)
        self.obs[CANDIDATES][at] = driver.last.feats[e]
        self.obs[MASK][at] = driver.last.mask[e]
        self.obs[DECISION][at] = driver.last_global[e]
        self.planner_choice[at] = driver.last.expert[e]

    def started(self, slots, episodes, obs, sim: BatchSim) -> None:
        self.row[slots] = 0
        self._state(slots, self.row[slots])

    def stepped(self, t_before, actions, obs, sim: BatchSim) -> None:
        e = np.flatnonzero(sim.active)
        chose = e[self.policy.decided[e]]
        if len(chose):
            rows = self.row[chose]
            self._decision(chose, rows)
            self.actions[chose, rows] = self.policy.picks[chose]
            self.rewards[chose, rows] = 0.0
            self.terminations[chose, rows] = False
            self.truncations[chose, rows] = False
        rows = self.row[e]
        self.rewards[e, rows] += sim.reward[e]
        self.terminations[e, rows] = sim.terminated[e]
        self.truncations[e, rows] = sim.truncated[e]
        ended = sim.terminated[e] | sim.truncated[e]
        due = sim.t[e] % self.interval == 0  # the next decision is at this state
        nxt = e[ended | due]
        self._state(nxt, self.row[nxt] + 1)  # the next decision's state, or the final one
        self.row[e[~ended & due]] += 1

    def finished(self, ends, obs, sim: BatchSim) -> None:
        slots = np.array([end.slot for end in ends], np.int64)
        mask = np.zeros(sim.num_envs, bool)
        mask[slots] = True
        self.policy.observe_final(sim, mask)
        self._decision(slots, self.row[slots] + 1)

    def episode(self, i: int, alpha: float, attrs: dict[str, Any]) -> Episode:
        """Slot i's finished episode as views of the buffers: valid until the slot is
        reset; ``copy_episode`` it to keep it longer."""
        n = int(self.row[i]) + 1
        return slot_episode(self, i, n, {**self.state.rows(i, n + 1, alpha), "step": self.step[i, : n + 1],
                                         "planner_choice": self.planner_choice[i, : n + 1]}, attrs)
