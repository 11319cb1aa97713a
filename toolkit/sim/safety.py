"""A LiDAR safety stop: caps each step's forward speed so that the robot disc, moving
straight ahead, cannot reach an obstacle the last scan saw; a robot stopped this way
turns towards the freer side. Any method can be wrapped with it (``ppo-safe``).

For a beam at angle theta to the heading with range d, the hit point lies at
(d cos theta, d sin theta) in the robot's frame. A disc of radius R = radius + margin
centred at (s, 0) touches it when (d cos theta - s)² + (d sin theta)² = R², so the
robot may travel s < d cos theta - sqrt(R² - (d sin theta)²) towards every point with
|d sin theta| < R ahead of it: v is capped at that, over dt. A step's arc (w != 0) is
taken as its chord, which points w dt / 2 off the heading: the angles are measured
from there (measured from the heading, a point abeam that the arc swings into would
not count); the margin covers the arc's bulge at these speeds. Turning in place never
collides (the robot is a disc).
"""

from __future__ import annotations

import numpy as np

from toolkit.sim.config import SimConfig


class SafetyStop:
    """Filter (v, w) actions of N envs by their last LiDAR scans.

    Args:
        config: the simulator's settings (robot radius, dt, beams, limits).
        margin: extra clearance kept from obstacles, m.
        turn_below: when the cap leaves less than this fraction of v_max and the robot
            is turning slower than half w_max, it turns at w_max towards the side whose
            beams see farther.
    """

    def __init__(self, config: SimConfig, margin: float = 0.1, turn_below: float = 0.1):
        if config.discrete_actions:
            raise ValueError("the safety stop filters continuous (v, w) actions")
        b = config.lidar_beams
        angle = 2 * np.pi * np.arange(b) / b
        self._angle = angle
        self._left = (angle > 0) & (angle < np.pi)
        self._right = angle > np.pi
        self.reach = config.robot_radius + margin
        self.config = config
        self.turn_below = turn_below
        self.stopped = 0
        """Steps on which the cap cut the speed (for reports)."""
        self.stuck = np.zeros(0, bool)
        """bool (N,) of the last call: the cap left the robot under ``turn_below`` of
        v_max where it asked for more."""

    def begin_episodes(self, env_ids: np.ndarray) -> None:
        """Nothing to clear: the stop holds no state between steps."""

    def travel(self, lidar: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
        """float (N,): how far each robot may drive along its step's chord (straight
        ahead for ``w`` None or 0), m (lidar: the observation, ranges / lidar_range;
        w: float (N,) turn rates, rad/s)."""
        d = lidar.astype(np.float64) * self.config.lidar_range
        off = 0.0 if w is None else np.asarray(w, np.float64)[:, None] * (0.5 * self.config.dt)
        angle = self._angle[None, :] - off
        cos = np.cos(angle)
        lateral = d * np.abs(np.sin(angle))
        inside = (cos > 1e-9) & (lateral < self.reach)  # beams exactly abeam are not ahead (cos(pi/2) is 6e-17)
        allowed = d * cos - np.sqrt(np.maximum(self.reach**2 - lateral**2, 0.0))
        return np.where(inside, allowed, np.inf).min(axis=1).clip(min=0.0)

    def __call__(self, lidar: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The filtered (v, w) float (N, 2) (a new array)."""
        c = self.config
        out = np.array(actions, dtype=np.float64, copy=True)
        cap = self.travel(lidar, out[:, 1]) / c.dt
        cut = out[:, 0] > cap
        self.stopped += int(cut.sum())
        out[:, 0] = np.minimum(out[:, 0], cap)
        self.stuck = (out[:, 0] < self.turn_below * c.v_max) & cut
        stuck = self.stuck & (np.abs(out[:, 1]) < 0.5 * c.w_max)
        if stuck.any():
            d = lidar[stuck]
            left = (d * self._left).sum(1) >= (d * self._right).sum(1)
            out[stuck, 1] = np.where(left, c.w_max, -c.w_max)
        return out
