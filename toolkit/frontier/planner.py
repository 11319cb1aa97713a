"""The batched frontier planner kernel: per env, decide whether to replan, plan
(Dijkstra, candidates, choice by alpha), and turn the path into an action.

Replanning happens when there is no waypoint, when it is reached, when a new obstacle
makes a cell of the path ahead untraversable, every ``replan_interval`` steps, and when
the waypoint's deadline passes (the waypoint is then blacklisted; a replan that keeps
the same waypoint keeps its deadline). When no candidate is left the env is
*exhausted*: the robot stops and keeps its score.
"""

import math

import numba
from numba import njit, prange

from toolkit.frontier.candidates import CAMERA, choose
from toolkit.frontier.control import follow
from toolkit.frontier.grid import ORTH, dijkstra, traversable, traversable_map
from toolkit.sim.rng import uniform

# Indices of the float64 parameter vector.
(Q_ALPHA_LO, Q_ALPHA_HI, Q_MIN_COST, Q_REPLAN, Q_REACH, Q_LOOKAHEAD, Q_TURN, Q_VMAX, Q_WMAX, Q_DT,
 Q_DEADLINE_SPEED, Q_DEADLINE_SLACK, Q_BLACK_RADIUS, Q_CHECK_AHEAD, Q_DISC_CELLS) = range(15)
N_PARAMS = 15


@njit(cache=True)
def plan_env(i, mode, method, alpha, grids, off, rows, cols, res, known, occ, searched, sr, sc, foot_dr, foot_dc,
             half_widths, params, black, n_black, path, stats, scratch, trav, stamps):
    """Plan for env i from cell (sr, sc) with the calling thread's scratch buffers:
    write the path to the chosen waypoint into ``path[i]`` and return (waypoint, path
    length, path cost in cells); waypoint -1 when no candidate is left."""
    tid = numba.get_thread_id()
    stamps[tid] += 1
    stamp = stamps[tid]
    buf = scratch[tid]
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
                        params[Q_DISC_CELLS], params[Q_MIN_COST] * ORTH if attempt % 2 == 0 else 1.0, black, n_black,
                        int(params[Q_BLACK_RADIUS]), stats)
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


@njit(parallel=True, cache=True)
def frontier_actions(mode, method, params, pose, world, t, known, occ, searched,
                     grids, offset, rows_w, cols_w, res_w, origin, foot_dr, foot_dc, half_widths,
                     rng, alpha, wp, path, path_len, path_pos, since_plan, deadline,
                     black, n_black, black_next, exhausted, decisions, stats, actions,
                     scratch, trav, stamps):
    """Fill ``actions`` (N, 2) with each env's (v, w) and update its planner state.

    An env whose step counter ``t`` is 0 has just started an episode: its state is
    cleared and its alpha drawn uniformly from [alpha_lo, alpha_hi] from its own stream.
    """
    for i in prange(pose.shape[0]):
        w = world[i]
        rows = rows_w[w]
        cols = cols_w[w]
        res = res_w[w]
        ox = origin[w, 0]
        oy = origin[w, 1]
        off = offset[w]
        if t[i] == 0:
            lo = params[Q_ALPHA_LO]
            alpha[i] = lo + (params[Q_ALPHA_HI] - lo) * uniform(rng, i)
            wp[i] = -1
            path_len[i] = 0
            path_pos[i] = 0
            since_plan[i] = 0
            n_black[i] = 0
            black_next[i] = 0
            exhausted[i] = False
            decisions[i] = 0
        if exhausted[i]:
            actions[i, 0] = 0.0
            actions[i, 1] = 0.0
            continue
        px = pose[i, 0]
        py = pose[i, 1]
        sr = min(max(int(math.floor((py - oy) / res)), 0), rows - 1)
        sc = min(max(int(math.floor((px - ox) / res)), 0), cols - 1)
        replan = wp[i] < 0 or since_plan[i] >= params[Q_REPLAN]
        if not replan:
            r = wp[i] // cols
            c = wp[i] - r * cols
            if math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py) < params[Q_REACH]:
                replan = True
        if not replan:
            deadline[i] -= 1
            if deadline[i] <= 0:
                black[i, black_next[i]] = wp[i]
                black_next[i] = (black_next[i] + 1) % black.shape[1]
                n_black[i] = min(n_black[i] + 1, black.shape[1])
                replan = True
        if not replan:
            stop = min(path_pos[i] + int(params[Q_CHECK_AHEAD]), path_len[i])
            for j in range(path_pos[i] + 1, stop):
                r = path[i, j] // cols
                c = path[i, j] - r * cols
                if not traversable(mode, grids, off, rows, cols, known[i], occ[i], r, c, foot_dr, foot_dc):
                    replan = True
                    break
        if replan:
            decisions[i] += 1
            since_plan[i] = 0
            path_pos[i] = 0
            got, length, cost = plan_env(i, mode, method, alpha[i], grids, off, rows, cols, res, known[i], occ[i],
                                         searched[i], sr, sc, foot_dr, foot_dc, half_widths, params,
                                         black[i], n_black[i], path, stats[i], scratch, trav, stamps)
            changed = got != wp[i]
            wp[i] = got
            path_len[i] = length
            if got < 0:
                exhausted[i] = True
                actions[i, 0] = 0.0
                actions[i, 1] = 0.0
                continue
            if changed:  # a periodic replan to the same waypoint keeps its deadline
                steps = cost * res / (params[Q_DEADLINE_SPEED] * params[Q_VMAX]) / params[Q_DT]
                deadline[i] = int(steps) + int(params[Q_DEADLINE_SLACK])
        since_plan[i] += 1
        v, om, pos = follow(px, py, pose[i, 2], path[i], path_len[i], path_pos[i], cols, res, ox, oy,
                            params[Q_LOOKAHEAD], params[Q_TURN], params[Q_VMAX], params[Q_WMAX], params[Q_DT],
                            mode, grids, off, rows, known[i], occ[i], foot_dr, foot_dc)
        path_pos[i] = pos
        actions[i, 0] = v
        actions[i, 1] = om
