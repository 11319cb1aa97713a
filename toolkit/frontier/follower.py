"""``guide-follower``: a robot that does nothing but follow the frontier guide
(``toolkit.frontier.guide``), the reference for what the guide's four values are worth
to a policy that sees them.

It turns towards the guide's bearing (``TURN_GAIN`` rad/s per rad, within w_max) and
drives at v_max times the bearing's cosine (0 when the point lies abeam or behind),
behind the LiDAR safety stop with the guide's way through doorways narrower than the
stop's margin (``toolkit.frontier.passage``); with no goal it stops. Its guide
is the run's (``collect --guide``: the values recorded are the ones it follows) or else
a guided policy's default (``GuideConfig``: camera frontier at alpha 0.5, the point 1 m
along the path). Its rollouts with their guide values are ``train_guided.yaml``'s warm
start: its action is a function of what the policy sees, so cloning it loses little.
It is a reference, not a planner. What it searched, and at which guide clearance, is in
docs/results/ (2026-12-24-guide-lookahead.md, 2026-12-24-guide-clearance-real-maps.md,
2026-12-24-narrow-doorway-pass.md, 2026-12-25-selector-guide-clearance.md).
"""

from __future__ import annotations

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.frontier.config import FrontierConfig
from toolkit.frontier.guide import FrontierGuide, GuideConfig
from toolkit.policy import BasePolicy
from toolkit.sim.batch import BatchSim
from toolkit.frontier.passage import NarrowPass

#: Turn rate per radian of bearing, 1/s.
TURN_GAIN = 2.0


def follow_action(values: np.ndarray, v_max: float, w_max: float, gain: float = TURN_GAIN) -> np.ndarray:
    """float64 (N, 2) of (v m/s, w rad/s) that head for the guide's point, from its
    values float32 (N, 4) (cos, sin of the bearing, distance share, has a goal)."""
    goal = values[:, 3]
    bearing = np.arctan2(values[:, 1], values[:, 0])
    v = v_max * np.clip(values[:, 0], 0.0, 1.0) * goal
    w = np.clip(gain * bearing, -w_max, w_max) * goal
    return np.stack([v, w], axis=1)


class GuideFollower(BasePolicy):
    """Follows ``guide`` (default: a guided policy's, camera frontier) over ``sim``, its
    planner with the settings ``frontier`` (default: the planners')."""

    def __init__(self, sim: BatchSim, guide: GuideConfig | None = None, frontier: FrontierConfig | None = None):
        self.guide = FrontierGuide(sim, guide or GuideConfig(method="camera-frontier"), frontier)
        self.safety = NarrowPass(sim, self.guide.planner)
        self._limits = (sim.config.v_max, sim.config.w_max)

    def begin_episodes(self, env_ids: np.ndarray, streams: np.ndarray) -> None:
        self.guide.begin_episodes(env_ids)
        self.safety.begin_episodes(env_ids)

    def act(self, obs, sim: BatchSim) -> np.ndarray:
        return self.safety(obs["lidar"], follow_action(self.guide.observe(sim), *self._limits))

    def episode_info(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        return self.guide.planner.episode_info(env_ids)  # the guide's alpha, plans, and whether it ran out

    def overlays(self, env: int, sim: BatchSim):
        return self.guide.overlays(env, sim)


def build(sim: BatchSim, cfg) -> GuideFollower:
    """The ``guide-follower`` method (the method registry's builder): it follows the
    run's guide where the run has one (a ``CollectConfig``'s), else the default."""
    guide = getattr(cfg, "guide", None)
    return GuideFollower(sim, guide if guide is not None and guide.enabled else None)


def check(cfg) -> None:
    """Refuse settings the follower cannot run."""
    if cfg.sim.discrete_actions:
        raise AutosearchError("guide-follower drives continuous (v, w): leave out discrete actions")
