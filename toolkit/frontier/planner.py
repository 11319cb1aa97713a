"""The batched frontier planner kernel: per env, decide whether to replan, plan
(Dijkstra, candidates, choice by alpha), and turn the path into an action.

Replanning happens when there is no waypoint, when it is reached, when a new obstacle
makes a cell of the path ahead untraversable, every ``replan_interval`` steps, and when
the waypoint's deadline passes (the waypoint is then blacklisted; a replan that keeps
the same waypoint keeps its deadline). When no candidate is left the env is
*exhausted*: the robot stops and keeps its score.
"""

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from toolkit.frontier.candidates import CAMERA, choose
from toolkit.frontier.control import follow
from toolkit.frontier.grid import ORTH, dijkstra, traversable, traversable_map

# Indices of the float64 parameter vector (resolution-free scalars; per-world ones
# are in ``Footprints``).
(Q_REPLAN, Q_REACH, Q_LOOKAHEAD, Q_TURN, Q_VMAX, Q_WMAX, Q_DT, Q_DEADLINE_SPEED, Q_DEADLINE_SLACK,
 Q_CHECK_AHEAD) = range(10)
N_PARAMS = 10


@njit(cache=True)
def plan_env(i, mode, method, alpha, grids, off, rows, cols, res, known, occ, searched, sr, sc, foot_dr, foot_dc,
             half_widths, disc_cells, min_cost, black_radius, black, n_black, path, stats, scratch):
    """Plan for env i from cell (sr, sc) with the calling thread's scratch buffers:
    write the path to the chosen waypoint into ``path[i]`` and return (waypoint, path
    length, path cost in cells); waypoint -1 when no candidate is left."""
    tid = numba.get_thread_id()
    scratch.stamps[tid] += 1
    stamp = scratch.stamps[tid]
    buf = scratch.bufs[tid]
    trav = scratch.trav
    dist = buf[0]
    parent = buf[1]
    order = buf[2]
    traversable_map(mode, grids, off, rows, cols, known, occ, foot_dr, foot_dc, trav[tid])
    settled = dijkstra(mode, grids, off, rows, cols, known, occ, sr, sc, trav[tid], dist, parent, order,
                       buf[3], buf[4], buf[5], buf[6], stamp)
    wp = -1
    # Candidates under min_cost are a last resort (a pass with min_cost 0 keeps the
    # robot from stopping beside an unsearched cell); a camera frontier with no
    # candidate left falls back to map frontiers (unknown space its LiDAR has not
    # mapped yet still holds unsearched cells) before it counts as exhausted.
    for attempt in range(4):
        m = method if attempt < 2 else 1 - method
        if m == method or method == CAMERA:
            wp = choose(m, alpha, known, occ, searched, rows, cols, order, settled, dist, half_widths,
                        disc_cells, min_cost * ORTH if attempt % 2 == 0 else 1.0, black, n_black, black_radius, stats)
        if wp >= 0:
            break
    if wp < 0:
        return -1, 0, 0.0
    length = 0
    k = wp
    while k >= 0:  # parent of the robot's cell is -1
        length += 1
        k = parent[k]
    cap = path.shape[1]
    # Walk back from the waypoint; keep the first ``cap`` cells from the robot.
    k = wp
    for j in range(length - 1, -1, -1):
        if j < cap:
            path[i, j] = k
        k = parent[k]
    return wp, min(length, cap), dist[wp] / ORTH


class PlannerState(NamedTuple):
    """Per-env planner state (N envs), written in place by ``frontier_actions``."""

    alpha: np.ndarray
    """float64 (N,): this episode's alpha."""
    waypoint: np.ndarray
    """int64 (N,): flat cell of the current waypoint, -1 for none."""
    path: np.ndarray
    """int64 (N, path_cap): flat cells from the robot to the waypoint."""
    path_len: np.ndarray
    """int64 (N,)."""
    path_pos: np.ndarray
    """int64 (N,): index of the path cell the robot is near."""
    since_plan: np.ndarray
    """int64 (N,): steps since the last plan."""
    deadline: np.ndarray
    """int64 (N,): steps left to reach the waypoint before it is blacklisted."""
    black: np.ndarray
    """int64 (N, blacklist_size): blacklisted waypoints (a ring)."""
    n_black: np.ndarray
    """int64 (N,)."""
    black_next: np.ndarray
    """int64 (N,): next ring slot."""
    exhausted: np.ndarray
    """bool (N,): no candidate was left; the robot stops."""
    decisions: np.ndarray
    """int64 (N,): planning decisions this episode."""
    stats: np.ndarray
    """float64 (N, 4): last decision's candidates, d, u, cost (cells)."""


class Footprints(NamedTuple):
    """Per-world (W worlds, any resolutions) footprint and utility-disc tables."""

    dr: np.ndarray
    """int64: row offsets of the traversability footprints, world w's at [off[w], off[w+1])."""
    dc: np.ndarray
    """int64: column offsets, likewise."""
    off: np.ndarray
    """int64 (W + 1,)."""
    half_widths: np.ndarray
    """int64: utility-disc half widths (``disc_half_widths``), world w's at [hw_off[w], hw_off[w+1])."""
    hw_off: np.ndarray
    """int64 (W + 1,)."""
    disc_cells: np.ndarray
    """float64 (W,): cells in world w's utility disc."""
    min_cost: np.ndarray
    """float64 (W,): ``min_cost`` in cells."""
    black_radius: np.ndarray
    """int64 (W,): ``blacklist_radius`` in cells."""


class Scratch(NamedTuple):
    """Planning buffers per numba thread over the largest world (see ``grid.dijkstra``)."""

    bufs: np.ndarray
    """int64 (threads, 7, cells)."""
    trav: np.ndarray
    """bool (threads, cells)."""
    stamps: np.ndarray
    """int64 (threads,)."""


@njit(parallel=True, cache=True)
def frontier_actions(mode, method, params, env, ws, planes, foot, st, actions, scratch):
    """Fill ``actions`` (N, 2) with each active env's (v, w) and update its planner
    state ``st`` (``PlannerState``); ``env``, ``ws`` and ``planes`` are the sim's
    ``EnvState``, ``WorldArrays`` and ``Planes``, ``foot`` the ``Footprints``.

    The loop only calls ``act_env``: inside a parallel loop numba 0.68 drops writes
    made through a named tuple's fields, inside a called function it does not."""
    active = env.active
    for i in prange(active.shape[0]):
        if active[i]:
            act_env(i, mode, method, params, env, ws, planes, foot, st, actions, scratch)


@njit(cache=True)
def act_env(i, mode, method, params, env, ws, planes, foot, st, actions, scratch):
    """One env's step of ``frontier_actions``."""
    pose = env.pose
    if st.exhausted[i]:
        actions[i, 0] = 0.0
        actions[i, 1] = 0.0
        return
    w = env.world[i]
    rows = ws.rows[w]
    cols = ws.cols[w]
    res = ws.res[w]
    ox = ws.origin[w, 0]
    oy = ws.origin[w, 1]
    off = ws.offset[w]
    foot_dr = foot.dr[foot.off[w]:foot.off[w + 1]]
    foot_dc = foot.dc[foot.off[w]:foot.off[w + 1]]
    known = planes.known[i]
    occ = planes.occupied[i]
    px = pose[i, 0]
    py = pose[i, 1]
    sr = min(max(int(math.floor((py - oy) / res)), 0), rows - 1)
    sc = min(max(int(math.floor((px - ox) / res)), 0), cols - 1)
    wp = st.waypoint
    replan = wp[i] < 0 or st.since_plan[i] >= params[Q_REPLAN]
    if not replan:
        r = wp[i] // cols
        c = wp[i] - r * cols
        if math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py) < params[Q_REACH]:
            replan = True
    if not replan:
        st.deadline[i] -= 1
        if st.deadline[i] <= 0:
            st.black[i, st.black_next[i]] = wp[i]
            st.black_next[i] = (st.black_next[i] + 1) % st.black.shape[1]
            st.n_black[i] = min(st.n_black[i] + 1, st.black.shape[1])
            replan = True
    if not replan:
        stop = min(st.path_pos[i] + int(params[Q_CHECK_AHEAD]), st.path_len[i])
        for j in range(st.path_pos[i] + 1, stop):
            r = st.path[i, j] // cols
            c = st.path[i, j] - r * cols
            if not traversable(mode, ws.grids, off, rows, cols, known, occ, r, c, foot_dr, foot_dc):
                replan = True
                break
    if replan:
        st.decisions[i] += 1
        st.since_plan[i] = 0
        st.path_pos[i] = 0
        got, length, cost = plan_env(i, mode, method, st.alpha[i], ws.grids, off, rows, cols, res, known, occ,
                                     planes.searched[i], sr, sc, foot_dr, foot_dc,
                                     foot.half_widths[foot.hw_off[w]:foot.hw_off[w + 1]], foot.disc_cells[w],
                                     foot.min_cost[w], foot.black_radius[w], st.black[i], st.n_black[i],
                                     st.path, st.stats[i], scratch)
        changed = got != wp[i]
        wp[i] = got
        st.path_len[i] = length
        if got < 0:
            st.exhausted[i] = True
            actions[i, 0] = 0.0
            actions[i, 1] = 0.0
            return
        if changed:  # a periodic replan to the same waypoint keeps its deadline
            steps = cost * res / (params[Q_DEADLINE_SPEED] * params[Q_VMAX]) / params[Q_DT]
            st.deadline[i] = int(steps) + int(params[Q_DEADLINE_SLACK])
    st.since_plan[i] += 1
    v, om, pos = follow(px, py, pose[i, 2], st.path[i], st.path_len[i], st.path_pos[i], cols, res, ox, oy,
                        params[Q_LOOKAHEAD], params[Q_TURN], params[Q_VMAX], params[Q_WMAX], params[Q_DT],
                        mode, ws.grids, off, rows, known, occ, foot_dr, foot_dc)
    st.path_pos[i] = pos
    actions[i, 0] = v
    actions[i, 1] = om
