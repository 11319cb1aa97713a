"""``ppo-fallback``: the trained policy, with camera frontier exploration taking the
robot over while the policy's search stalls.

A reactive policy that sees crops of 8 m and 32 m can circle rooms it has searched
while the way out is a door it passed; a planner with the whole map finds the door.
So each env is driven by the policy until, over its last ``window_s`` seconds of
driving, it searched less than ``stall_m2``; the planner (CFE, alpha from the run's
alpha range) then drives until it has searched ``handback_m2`` more, or has no goal
left, and hands back with a fresh window (``FallbackConfig``).

Both act at every step, whoever drives, so the planner's map and the recurrent
policy's memory follow the whole episode. ``episode_info``'s ``decisions`` counts the
steps the planner drove (``alpha`` is its alpha).
"""

from __future__ import annotations

import numpy as np

from toolkit.frontier.policy import FrontierPolicy
from toolkit.policy import BasePolicy
from toolkit.rl.method import PPOPolicy, trained_with_safety
from toolkit.sim.batch import BatchSim


class HandOver:
    """Who drives each of ``n`` envs under ``rule`` (a ``FallbackConfig``) with steps of
    ``dt`` seconds: ``update`` is called once per step with the searched cells so far.

    The policy is stalled when its last ``window`` steps of driving (``window_s / dt``,
    at least 1) added less than ``stall_m2``; a window begins when the policy takes
    the robot, so it cannot stall before it has driven ``window`` steps.
    """

    def __init__(self, n: int, rule, dt: float):
        self.rule = rule
        self.window = max(1, int(round(rule.window_s / dt)))
        self.planner = np.zeros(n, bool)
        """True where the planner drives."""
        self._ring = np.zeros((n, self.window), np.int64)  # cells at the policy's last steps
        self._own = np.zeros(n, np.int64)  # steps the policy has driven since it took the robot
        self._mark = np.zeros(n, np.int64)  # cells when the planner took over
        self._rows = np.arange(n)

    def begin(self, env_ids: np.ndarray) -> None:
        """Those envs begin episodes, driven by the policy."""
        self.planner[env_ids] = False
        self._own[env_ids] = 0

    def update(self, cells: np.ndarray, cell_m2: np.ndarray, exhausted: np.ndarray) -> np.ndarray:
        """Who drives this step (``planner``), from the searched cells (int64 (N,)) and
        cell areas (float (N,), m²) before it and where the planner has no goal left."""
        rule = self.rule
        back = self.planner & (((cells - self._mark) * cell_m2 >= rule.handback_m2) | exhausted)
        self.planner[back] = False
        self._own[back] = 0
        mine = ~self.planner
        slot = self._own % self.window
        then = self._ring[self._rows, slot]  # ``window`` of its steps ago, once the ring is full
        stalled = mine & (self._own >= self.window) & ((cells - then) * cell_m2 < rule.stall_m2)
        self._ring[self._rows[mine], slot[mine]] = cells[mine]
        self._own[mine] += 1
        self.planner[stalled] = True
        self._mark[stalled] = cells[stalled]
        return self.planner


class FallbackPolicy(BasePolicy):
    """The policy of ``checkpoint`` with camera frontier exploration as its fallback.

    Args:
        sim: the simulator (its settings must match the checkpoint's).
        checkpoint: a file written by ``autosearch train``.
        alpha_range: the planner's alpha range.
        frontier: planner parameters (``FrontierConfig``).
        rule: the hand-over thresholds (``FallbackConfig``).
        safety: the policy's actions pass the LiDAR safety stop.
    """

    def __init__(self, sim: BatchSim, checkpoint: str, alpha_range, frontier, rule, safety: bool = False):
        self.policy = PPOPolicy(sim, checkpoint, safety=safety)
        self.planner = FrontierPolicy(sim, "camera-frontier", alpha_range, frontier)
        self.hand = HandOver(sim.num_envs, rule, sim.config.dt)
        self.planner_steps = np.zeros(sim.num_envs, np.int64)
        self._actions = np.zeros((sim.num_envs, 2))

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        self.policy.begin_episodes(env_ids, streams)
        self.planner.begin_episodes(env_ids, streams)
        self.hand.begin(env_ids)
        self.planner_steps[env_ids] = 0

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        own = self.policy.act(obs, sim)
        planned = self.planner.act(obs, sim)
        driving = self.hand.update(sim.searched_cells, sim.store.res[sim.world] ** 2, self.planner.exhausted)
        np.copyto(self._actions, np.where(driving[:, None], planned, own))
        self.planner_steps += driving & sim.active
        return self._actions

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        info = self.planner.episode_info(env_ids)
        info["decisions"] = self.planner_steps[env_ids].copy()
        return info

    def overlays(self, env: int, sim: BatchSim):
        return self.planner.overlays(env, sim) if self.hand.planner[env] else []


def build(sim: BatchSim, cfg) -> FallbackPolicy:
    """The ``ppo-fallback`` method (the method registry's builder)."""
    return FallbackPolicy(sim, cfg.checkpoint_file, cfg.alpha_range, cfg.frontier, cfg.fallback,
                          safety=trained_with_safety(cfg))
