"""``FrontierGuide``: where a frontier planner would go, as an observation for a policy.

A policy that sees 8 m and 32 m crops cannot tell which way the unsearched space lies
once everything in view is searched (the looping in clusters of rooms). The guide runs
a frontier planner beside the policy, on the robot's own maps (never the ground
truth), without driving: it replans every ``replan_interval`` steps, when the robot
has left its path or reached its goal, and never gives a goal up as late (the robot is
not following it). A goal the robot has stayed within the planner's ``reach`` of for
``CIRCLED_S`` seconds, chosen again at every replan there, is given up (the planner's
blacklist): it is one the robot cannot search from where it can stand (a robot
heading for a point a few centimetres away circles it). Its path keeps ``clearance``
beyond the robot's radius from known obstacles where it can, more than the planners'
own, so that a robot heading along it stays outside the safety stop's margin; where no
goal is reachable so, the path keeps the robot's footprint alone (``planner``), so the
guide never leaves a policy without a goal where the robot fits. ``observe`` returns,
per env, float32 (N, ``DIM``):

- cos and sin of the bearing, in the robot's frame (0 = ahead, counter-clockwise), of
  the point ``lookahead`` metres along the planned path (the way to the goal, not the
  straight line through a wall);
- d / (d + ``distance_scale``), d the path length left to the goal, m: 0 at the goal,
  towards 1 far away;
- 1 where the planner has a goal; 0 (and zeros elsewhere) where it has none: nothing
  reachable is left unsearched, or the episode has just begun.

``GuidedPolicy`` runs a guide beside any method's policy, so that ``collect --guide``
records what a guided policy would have seen at every observation.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.frontier.config import FrontierConfig
from toolkit.frontier.planner import blacklist
from toolkit.frontier.policy import FrontierPolicy
from toolkit.policy import BasePolicy, Policy
from toolkit.sim.batch import BatchSim
from toolkit.sim.observation import GUIDE_DIM as DIM

#: A deadline slack no episode reaches: the guide never blacklists a goal as late.
_NO_DEADLINE = 10 ** 9

#: Seconds within ``reach`` of one goal after which the guide gives it up. A robot that
#: drives to a goal crosses the 0.5 m of ``reach`` in about a second.
CIRCLED_S = 5.0

#: Settings added after guides were first saved (checkpoints, datasets): a saved guide
#: without one was made with this value (the planners' own clearance).
ADDED_FIELDS = {"clearance": 0.02}


def saved_guide(saved: dict[str, Any] | None) -> dict[str, Any]:
    """A GuideConfig saved as a dict, with the value of every ``ADDED_FIELDS`` it lacks;
    {} (no guide, today's defaults) for none saved or one of method ``none``."""
    if not saved or saved.get("method", "none") == "none":
        return {}
    return {**ADDED_FIELDS, **saved}


@dataclasses.dataclass(frozen=True)
class GuideConfig:
    """The frontier guide of a policy (``TrainConfig.guide``)."""

    method: str = "none"
    """``camera-frontier`` or ``map-frontier``: the planner whose goal the policy sees
    (``observe``'s four values end its ``state`` group); ``none``: no guide."""
    alpha: float = 0.5
    """The planner's alpha (distance against utility)."""
    replan_interval: int = 8
    """Replan at least every this many steps (more often costs planner time)."""
    lookahead: float = 1.0
    """The bearing is to the path's point this far along it, m. Short, because a
    bearing far along the path points through the corners of rooms (the measurements
    that chose 1 m: docs/results/2026-12-24-guide-lookahead.md)."""
    distance_scale: float = 10.0
    """Path length that maps to 0.5, m."""
    off_path: float = 1.5
    """Replan when the robot is farther than this from its path, m."""
    plan_resolution: float = 0.5
    """The planner's graph cell, m (``FrontierConfig.plan_resolution``; paths are
    still refined on the grid). Coarser cells plan for less, but guide a policy worse
    (docs/results/2026-12-23-frontier-guide-first-runs.md)."""
    clearance: float = 0.3
    """Extra clearance the guide's path keeps from known obstacles beyond the robot's
    radius, m (``FrontierConfig.clearance``, the planners' 0.02). A path outside the
    safety stop's margin keeps a robot that follows it clear of the stop; it was chosen
    when, 0.02 m from a wall, such a robot stalled at corners between the guide's pull
    and the stop's escape turn (docs/results/2026-12-24-guide-clearance-real-maps.md).
    Since the guide's way through (``toolkit.frontier.passage``) it does not stall
    there, and in cluttered rooms 0.3 m holds it inside the margin
    (docs/results/2026-12-25-selector-guide-clearance.md). A preference: beyond
    doorways narrower than 2 (radius + clearance) = 1.3 m, where no goal is reachable
    keeping it, the path keeps the robot's footprint alone."""

    def __post_init__(self) -> None:
        if self.method not in ("none", "camera-frontier", "map-frontier"):
            raise AutosearchError(f"guide.method {self.method!r}: use none, camera-frontier or map-frontier")
        if not 0.0 <= self.alpha <= 1.0:
            raise AutosearchError(f"guide.alpha must lie in [0, 1], got {self.alpha!r}")
        if self.replan_interval < 1 or not (self.lookahead > 0 and self.distance_scale > 0 and self.off_path > 0
                                            and self.plan_resolution > 0 and self.clearance >= 0):
            raise AutosearchError("guide needs replan_interval >= 1, positive lookahead, distance_scale, off_path "
                                  "and plan_resolution, and clearance >= 0")

    @property
    def enabled(self) -> bool:
        return self.method != "none"

    @property
    def dim(self) -> int:
        """Values the guide adds to the policy's ``state`` group."""
        return DIM if self.enabled else 0


class FrontierGuide:
    """The guide of ``config`` over ``sim`` (worlds of any resolutions)."""

    def __init__(self, sim: BatchSim, config: GuideConfig, frontier: FrontierConfig | None = None):
        if not config.enabled:
            raise ValueError("FrontierGuide needs a guide method")
        self.config = config
        planner = dataclasses.replace(frontier or FrontierConfig(), replan_interval=config.replan_interval,
                                      deadline_slack=_NO_DEADLINE, plan_resolution=config.plan_resolution,
                                      clearance=config.clearance)
        # the guide drives nothing: no recovery turn, it only plans again
        self.planner = FrontierPolicy(sim, config.method, (config.alpha, config.alpha), planner, recovery=False)
        n = sim.num_envs
        self.out = np.zeros((n, DIM), np.float32)
        self._rows = np.arange(n)
        self._near = np.zeros(n, np.int64)  # steps in a row within reach of the same goal
        self._near_goal = np.full(n, -1, np.int64)
        self._circled = int(np.ceil(CIRCLED_S / sim.config.dt))

    def begin_episodes(self, env_ids: np.ndarray) -> None:
        """Those envs have just begun episodes: their planner starts afresh."""
        ids = np.asarray(env_ids, np.int64)
        self.planner.begin_episodes(ids, np.zeros(len(ids), np.uint64))  # a fixed alpha draws nothing
        self._near[ids] = 0
        self._near_goal[ids] = -1

    def _give_up_circled_goals(self, sim: BatchSim) -> None:
        """Blacklist the goals of envs that have stayed within ``reach`` of them for
        ``CIRCLED_S``, and replan those envs now."""
        st, cfg = self.planner.state, self.config
        goal = st.waypoint
        x, y = self._cells_xy(sim, np.maximum(goal, 0))
        near = self._has_goal() & (np.hypot(x - sim.pose[:, 0], y - sim.pose[:, 1]) < self.planner.config.reach)
        same = near & (goal == self._near_goal)
        self._near = np.where(same, self._near + 1, near.astype(np.int64))
        self._near_goal = np.where(near, goal, -1)
        for i in np.flatnonzero(self._near >= self._circled):
            blacklist(i, st, goal[i])
            st.since_plan[i] = cfg.replan_interval
            self._near[i] = 0
            self._near_goal[i] = -1

    def _cells_xy(self, sim: BatchSim, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        store, w = sim.store, sim.world
        cols, res = store.cols[w], store.res[w]
        return (store.origin[w, 0] + (cells % cols + 0.5) * res, store.origin[w, 1] + (cells // cols + 0.5) * res)

    def _has_goal(self) -> np.ndarray:
        st = self.planner.state
        return (st.path_len > 0) & (st.waypoint >= 0) & ~st.exhausted

    def observe(self, sim: BatchSim) -> np.ndarray:
        """float32 (N, ``DIM``) for the sim's current state (see the module doc)."""
        st, cfg = self.planner.state, self.config
        pose = sim.pose
        at = st.path[self._rows, np.minimum(st.path_pos, np.maximum(st.path_len - 1, 0))]
        x, y = self._cells_xy(sim, at)
        strayed = self._has_goal() & (np.hypot(x - pose[:, 0], y - pose[:, 1]) > cfg.off_path)
        st.since_plan[strayed] = cfg.replan_interval
        # an exhausted planner stays so for its episode; new map may open new goals
        retry = st.exhausted & (sim.t % cfg.replan_interval == 0)
        st.exhausted[retry] = False
        st.waypoint[retry] = -1
        self._give_up_circled_goals(sim)
        self.planner.act(None, sim)
        res = sim.store.res[sim.world]
        last = np.maximum(st.path_len - 1, 0)
        j = np.minimum(st.path_pos + np.maximum(np.rint(cfg.lookahead / res), 1).astype(np.int64), last)
        tx, ty = self._cells_xy(sim, st.path[self._rows, j])
        bearing = np.arctan2(ty - pose[:, 1], tx - pose[:, 0]) - pose[:, 2]
        d = np.hypot(tx - pose[:, 0], ty - pose[:, 1]) + (last - j) * res
        out = self.out
        out[:, 0] = np.cos(bearing)
        out[:, 1] = np.sin(bearing)
        out[:, 2] = d / (d + cfg.distance_scale)
        out[:, 3] = 1.0
        out[~self._has_goal()] = 0.0
        return out

    def overlays(self, env: int, sim: BatchSim):
        """The guide's path and goal (``FrontierPolicy.overlays``)."""
        return self.planner.overlays(env, sim)


class GuidedPolicy(BasePolicy):
    """``driver`` drives; ``guide`` observes every state the driver acts on, once per
    step as in training, and ``values`` holds its float32 (N, ``DIM``) of the current
    step (``collect --guide``). Episode figures and drawings are the driver's."""

    def __init__(self, driver: Policy, guide: FrontierGuide):
        self.driver, self.guide = driver, guide
        self.values = guide.out

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        self.driver.begin_episodes(env_ids, streams)
        self.guide.begin_episodes(env_ids)

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        self.guide.observe(sim)  # before the driver moves anything: the state it acts on
        return self.driver.act(obs, sim)

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        return self.driver.episode_info(env_ids)

    def overlays(self, env: int, sim: BatchSim):
        return self.driver.overlays(env, sim)
