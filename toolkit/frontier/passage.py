"""The LiDAR safety stop, its steps checked on the robot's map, with a way through
doorways narrower than its margin.

The stop (``toolkit.sim.safety``) keeps the robot disc plus 0.1 m from every beam
ahead, so a robot stands still before a 0.9 m doorway it fits through with 10 cm to
spare, and a robot that follows the frontier guide, or a policy that sees it, goes no
further in an office. ``NarrowPass`` is the stop beside a frontier planner on the
robot's own map (a guide's), which has a way through, with three more rules:

- where the stop leaves a robot that asked to drive forward standing
  (``SafetyStop.stuck``), the planner's own follower takes the step instead
  (``control.follow``: through a doorway the robot only just fits, slowly and towards
  its middle), while the planner has a goal; else the stop's escape turn stands. The
  follower's step keeps the disc off every cell neither sensor has seen: the stop's
  margin keeps the robot off what no beam has hit yet (the corner of a shelf between
  two beams), and a step inside that margin must not run into it;
- every step, the robot's or the follower's, then keeps the radius plus a millimetre
  from every obstacle the robot has sensed and from the unknown cells beside them
  (``control.safe_speed``, the follower's own check of the simulator's sub-steps).
  A robot inside the stop's margin, as in a doorway, is then safe on an arc the stop
  does not see: it checks only beams ahead, and the map holds every scan so far,
  jambs a 36-beam scan misses between its beams included;
- a robot the follower has not moved on for ``STILL`` steps turns once round in place,
  so that the LiDAR maps the jambs of a doorway it fits by a centimetre.

Elsewhere the stop's action stands: a robot that is not stuck and not about to touch
what its map holds drives as behind the stop alone.

``MapCheck`` is the second rule alone, for a policy without a guide (``ppo`` behind the
stop, ``ppo-safe``), on the obstacle cells of the robot's map (no costmap, so without
the unknown cells beside them): a thin obstacle a scan saw once keeps the robot off
after the beams have passed it by. Evaluation uses it; training does not (the
end-to-end config's figures were trained without it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from toolkit.frontier.control import clearance_at, safe_speed
from toolkit.frontier.planner import env_views, sync_maps
from toolkit.frontier.policy import FrontierPolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.geometry import disc_collides
from toolkit.sim.motion import move
from toolkit.sim.safety import SafetyStop


@njit(cache=True)
def _check(i, p, env, ws, planes, geo, tm, em, st, scratch, actions, limit, out):
    w = env.world[i]
    px = env.pose[i, 0]
    py = env.pose[i, 1]
    # an exhausted or turning planner's step left its costmap as it was
    stale = st.exhausted[i] or st.recover[i] > 0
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
    """For each env i of ``rows``, on the map of the planner whose kernel arguments
    these are (``FrontierPolicy.kernel_args``), which has just acted on this state (so
    its costmap holds every obstacle sensed, or is brought up to date here where the
    planner's step did not): with ``limit`` > 0, the robot's clearance up to ``limit`` m
    (``control.clearance_at``) in ``out[i]``; else the speed at which it may take the
    step ``actions[i]`` of v > 0 (``control.safe_speed``). Other envs are left as they
    are."""
    for k in prange(rows.shape[0]):
        _check(rows[k], p, env, ws, planes, geo, tm, em, st, scratch, actions, limit, out)


@njit(cache=True)
def _plane_speed(i, env, ws, occupied, actions, frac, radius, dt, scratch):
    w = env.world[i]
    rows = ws.rows[w]
    cols = ws.cols[w]
    res = ws.res[w]
    ox = ws.origin[w, 0]
    oy = ws.origin[w, 1]
    plane = occupied[i]
    need = radius + 1e-3
    if disc_collides(plane, 0, rows, cols, (env.pose[i, 0] - ox) / res, (env.pose[i, 1] - oy) / res, need / res):
        need = radius  # already nearer than that: keep what it has, so it can back out
    v = actions[i, 0]
    for tries in range(6):
        scratch[i, :] = env.pose[i, :]
        hit, _ = move(scratch, i, v, actions[i, 1], dt, frac * res, plane, 0, rows, cols, res, ox, oy, need)
        if not hit:
            return v
        v *= 0.5
    return 0.0


@njit(parallel=True, cache=True)
def plane_speeds(env, ws, occupied, rows, actions, frac, radius, dt, scratch, out):
    """For each env i of ``rows``: the speed, ``actions[i]``'s v (> 0) halved up to
    five times or 0, at which the simulator's sub-steps of the step
    (``toolkit.sim.motion.move``) keep the disc of ``radius`` plus a millimetre (or the
    clearance it has, if less) off every cell of the robot's map ``occupied`` (its
    planes) in ``out[i]``; ``scratch`` float (N, 3) poses."""
    for k in prange(rows.shape[0]):
        i = rows[k]
        out[i] = _plane_speed(i, env, ws, occupied, actions, frac, radius, dt, scratch)


#: Steps in a row without moving on before the follower turns once round.
STILL = 4


class MapCheck:
    """``SafetyStop`` for ``sim`` whose forward steps also keep off the obstacle cells
    the robot's map holds (``plane_speeds``); called as the stop is, told of each env's
    new episode as a policy is."""

    def __init__(self, sim: BatchSim):
        self.sim = sim
        self.stop = SafetyStop(sim.config)
        self.slowed = 0
        """Steps on which the map cut the speed the stop left (for reports)."""
        self._v = np.zeros(sim.num_envs)
        self._poses = np.zeros((sim.num_envs, 3))

    def begin_episodes(self, env_ids: np.ndarray) -> None:
        """Nothing to clear: the map is the simulator's."""

    def _speeds(self, out: np.ndarray, ahead: np.ndarray) -> None:
        """``self._v[ahead]``: the speeds the map allows the steps ``out[ahead]``."""
        sim, c = self.sim, self.sim.config
        plane_speeds(sim.env_state, sim.store.arrays, sim.planes.occupied, ahead, out, c.substep_fraction,
                     c.robot_radius, c.dt, self._poses, self._v)

    def checked(self, out: np.ndarray) -> np.ndarray:
        """``out`` (v, w) float (N, 2), each forward step's v cut to what the map allows."""
        ahead = np.flatnonzero((out[:, 0] > 0) & self.sim.active)
        self._speeds(out, ahead)
        self.slowed += int((self._v[ahead] < out[ahead, 0]).sum())
        out[ahead, 0] = np.minimum(out[ahead, 0], self._v[ahead])
        return out

    def __call__(self, lidar: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The filtered (v, w) float (N, 2) (a new array)."""
        return self.checked(self.stop(lidar, actions))


class NarrowPass(MapCheck):
    """``MapCheck`` beside ``planner`` (a guide's ``FrontierPolicy`` on the robot's
    map, stepped on the state before each call, so that its actions are those of the
    state the robot acts on), checking on the planner's costmap (``control.safe_speed``),
    with its follower's way through narrow stretches."""

    def __init__(self, sim: BatchSim, planner: FrontierPolicy):
        if planner.oracle:
            raise ValueError("NarrowPass reads the robot's own map: an oracle's planner has none")
        super().__init__(sim)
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

    def _speeds(self, out: np.ndarray, ahead: np.ndarray) -> None:
        # on the planner's costmap, the unknown cells beside obstacles included
        check_steps(*self.planner.kernel_args(self.sim), ahead, out, 0.0, self._v)

    def begin_episodes(self, env_ids: np.ndarray) -> None:
        """Those envs have just begun episodes: none is in a narrow stretch."""
        self.through[env_ids] = False
        self.still[env_ids] = 0
        self.turn[env_ids] = 0

    def __call__(self, lidar: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The filtered (v, w) float (N, 2) (a new array)."""
        sim = self.sim
        out = self.stop(lidar, actions)
        self._clear[:] = np.inf
        check_steps(*self.planner.kernel_args(sim), np.flatnonzero((self.stop.stuck | self.through) & sim.active),
                    out, self.stop.reach, self._clear)
        own = self.planner.actions
        inside = self._clear < self.stop.reach
        take = (self.stop.stuck | self.through & inside) & ((own[:, 0] > 0) | (own[:, 1] != 0)) & sim.active
        out[take] = own[take]  # (0, 0): the planner has no goal, and the stop's action stands
        self.through = take & inside
        self.passed += int(take.sum())
        self.checked(out)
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


def safety_stop(sim: BatchSim, guide=None, map_check: bool = False):
    """The safety stop of a robot driven over ``sim``: ``NarrowPass`` beside the
    planner of ``guide`` (a ``FrontierGuide``); without one, ``MapCheck`` on the
    robot's map where ``map_check``, else the LiDAR's ``SafetyStop`` alone. Each is
    called as ``stop(lidar, actions)`` and told of new episodes (``begin_episodes``)."""
    if guide is not None:
        return NarrowPass(sim, guide.planner)
    return MapCheck(sim) if map_check else SafetyStop(sim.config)
