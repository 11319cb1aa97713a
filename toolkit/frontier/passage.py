"""The LiDAR safety stop with a way through doorways narrower than its margin.

The stop (``toolkit.sim.safety``) keeps the robot disc plus 0.1 m from every beam
ahead, so a robot stands still before a 0.9 m doorway it fits through with 10 cm to
spare, and a robot that follows the frontier guide, or a policy that sees it, goes no
further in an office. ``NarrowPass`` is the stop beside a frontier planner on the
robot's own map (a guide's), which has a way through, and takes two more steps:

- where the stop leaves a robot that asked to drive forward standing
  (``SafetyStop.stuck``), the planner's own follower takes the step instead
  (``control.follow``: through a doorway the robot only just fits, slowly and towards
  its middle), while the planner has a goal; else the stop's escape turn stands;
- every step, the robot's or the follower's, then keeps the radius plus a millimetre
  from every obstacle the robot has sensed and from the unknown cells beside them
  (``control.safe_speed``, the follower's own check of the simulator's sub-steps).
  A robot inside the stop's margin, as in a doorway, is then safe on an arc the stop
  does not see: it checks only beams ahead, and the map holds every scan so far,
  jambs a 36-beam scan misses between its beams included.

Elsewhere the stop's action stands: a robot that is not stuck and not about to touch
what its map holds drives as behind the stop alone.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from toolkit.frontier.control import clearance_at, safe_speed
from toolkit.frontier.planner import env_views, sync_maps
from toolkit.frontier.policy import FrontierPolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.safety import SafetyStop


@njit(cache=True)
def _check(i, p, env, ws, planes, geo, tm, em, st, scratch, actions, limit, out):
    w = env.world[i]
    px = env.pose[i, 0]
    py = env.pose[i, 1]
    stale = st.exhausted[i] or st.recover[i] > 0  # the planner's step left its costmap as it was
    if limit <= 0.0 and not stale:
        # The usual case, far from what the map holds: the costmap's distance at the
        # robot's cell, less the way to the cell's centre and a cell's diagonal for the
        # unknown cells beside obstacles, outreaches the whole step.
        res = ws.res[w]
        cols = ws.cols[w]
        gx = (px - ws.origin[w, 0]) / res
        gy = (py - ws.origin[w, 1]) / res
        r = int(math.floor(gy))
        c = int(math.floor(gx))
        if 0 <= r < ws.rows[w] and 0 <= c < cols:
            slack = em.clear[i, r * cols + c] - math.hypot(gx - (c + 0.5), gy - (r + 0.5)) - math.sqrt(2.0)
            if slack * res >= p.radius + 1e-3 + abs(actions[i, 0]) * p.dt:
                out[i] = actions[i, 0]
                return
    if stale:
        m, _ = sync_maps(i, p, env, ws, planes, geo, tm, em, scratch, w)
    else:
        m, _ = env_views(i, p, ws, planes, geo, tm, em, scratch, w)
    if limit > 0.0:
        out[i] = clearance_at(m, px, py, limit)
    else:
        out[i] = safe_speed(m, p, px, py, env.pose[i, 2], actions[i, 0], actions[i, 1])


@njit(parallel=True, cache=True)
def check_steps(p, env, ws, planes, geo, tm, em, st, scratch, rows, actions, limit, out):
    """For each env of ``rows``, on the map of the planner whose kernel arguments these
    are (``FrontierPolicy.kernel_args``) and which has just acted on this state (its
    costmap then holds every obstacle sensed): with ``limit`` > 0, the robot's
    clearance up to ``limit`` m (``control.clearance_at``) in ``out[i]``; else the
    speed at which it may take the step ``actions[i]`` of v > 0 (``control.safe_speed``).
    Other envs are left as they are."""
    for k in prange(rows.shape[0]):
        _check(rows[k], p, env, ws, planes, geo, tm, em, st, scratch, actions, limit, out)


#: Steps in a row without moving on before the follower turns once round.
STILL = 4


class NarrowPass:
    """``SafetyStop`` for ``sim`` with the way through of ``planner`` (a
    ``FrontierPolicy`` on the robot's map, a guide's, stepped on the state before
    each call, so that its actions are those of the state the robot acts on); called
    as the stop is, told of each env's new episode as a policy is."""

    def __init__(self, sim: BatchSim, planner: FrontierPolicy):
        if planner.oracle:
            raise ValueError("NarrowPass reads the robot's own map: an oracle's planner has none")
        self.sim = sim
        self.stop = SafetyStop(sim.config)
        self.planner = planner
        self.passed = 0
        """Steps the planner's follower drove (for reports)."""
        n = sim.num_envs
        self.through = np.zeros(n, bool)
        """The planner's follower drives the env through a narrow stretch."""
        self.still = np.zeros(n, np.int64)
        """Steps in a row the follower has driven the env without moving it on."""
        self.turn = np.zeros(n, np.int64)
        """Steps left of the env's turn once round in place."""
        c = sim.config
        self._turn_steps = int(np.ceil(2 * np.pi / (c.w_max * c.dt)))
        self._w_max = c.w_max
        self._clear = np.zeros(n)
        self._v = np.zeros(n)

    def begin_episodes(self, env_ids: np.ndarray) -> None:
        """Those envs have just begun episodes: none is in a narrow stretch."""
        self.through[env_ids] = False
        self.still[env_ids] = 0
        self.turn[env_ids] = 0

    def __call__(self, lidar: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The filtered (v, w) float (N, 2) (a new array)."""
        sim = self.sim
        args = self.planner.kernel_args(sim)
        out = self.stop(lidar, actions)
        self._clear[:] = np.inf
        check_steps(*args, np.flatnonzero((self.stop.stuck | self.through) & sim.active), out, self.stop.reach,
                    self._clear)
        own = self.planner.actions
        inside = self._clear < self.stop.reach
        take = (self.stop.stuck | self.through & inside) & ((own[:, 0] > 0) | (own[:, 1] != 0)) & sim.active
        out[take] = own[take]  # (0, 0): the planner has no goal, and the stop's action stands
        self.through = take & inside
        self.passed += int(take.sum())
        ahead = np.flatnonzero((out[:, 0] > 0) & sim.active)
        check_steps(*args, ahead, out, 0.0, self._v)
        out[ahead, 0] = np.minimum(out[ahead, 0], self._v[ahead])
        # The follower, wedged in a doorway it fits by a centimetre, can swing between
        # its blocked turn and its turn back to the path, scanning from the same two
        # headings: after STILL such steps, turn once round so the LiDAR maps the jambs.
        turning = (self.turn > 0) & sim.active
        self.still = np.where(take & (out[:, 0] <= 0.0) & ~turning, self.still + 1, 0)
        start = self.still >= STILL
        self.turn[start] = self._turn_steps
        self.still[start] = 0
        turning |= start
        out[turning] = (0.0, self._w_max)
        self.turn[turning] -= 1
        return out


def safety_stop(sim: BatchSim, guide=None):
    """The safety stop of a robot driven over ``sim``: ``NarrowPass`` beside the
    planner of ``guide`` (a ``FrontierGuide``), the LiDAR's ``SafetyStop`` alone
    without one. Either is called as ``stop(lidar, actions)``."""
    return SafetyStop(sim.config) if guide is None else NarrowPass(sim, guide.planner)
