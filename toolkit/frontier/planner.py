"""The batched frontier planner kernel: per env, keep the costmap up to date, decide
whether to replan, plan (graph search, candidates, choice by alpha, fine path), and turn
the path into an action.

Replanning happens when there is no waypoint, when it is reached, when a new obstacle
makes a cell of the path ahead untraversable, every ``replan_interval`` steps, and when
the waypoint's deadline passes (the waypoint is then blacklisted; a replan that keeps
the same waypoint keeps its deadline).

A planner gives up only when the robot truly cannot go on. A plan keeps the planners'
margin (``FrontierConfig.clearance``) from walls; when it finds no candidate, it is
retried on a graph of the cells where the robot itself fits (the simulator's own rule:
the disc at the cell centre overlaps no known obstacle), the cells inside the margin
dear (``costmap.Q_NARROW``): a doorway the robot only just fits is a way on, taken
slowly and through its middle (``control.follow``). When that too finds nothing, the
robot turns once round in place (the LiDAR maps what its scans left unknown about it)
and plans again; only then is it *exhausted*: it stops and keeps its score
(``map_complete`` when no frontier of its kind was left, map frontier's paper rule).

A plan: (1) bring the planning graph up to date (``blocks``: the dirty blocks of grids
finer than the planning resolution; at k = 1 the labels about the tiles sensed since
the last plan); (2) seed the graph search at the robot's node, or, when the robot
stands in a lethal cell, at the nodes an escape search reaches through cells at least
as clear as its own; (3) Dijkstra over the graph; (4) choose the waypoint; (5) A* on
the fine grid along the corridor of blocks the graph path crosses, which always holds
a path because the graph's joins are the fine grid's.
"""

import math

import numba
from numba import njit, prange

import numpy as np

from toolkit.frontier.blocks import (build_graph, known_free, label_cells, mark_knowledge, rebuild_dirty, rebuild_fronts,
                                     update_labels)
from toolkit.frontier.candidates import choose
from toolkit.frontier.constants import CAMERA, GROUND_TRUTH, MAP, MAX_COMPONENTS, ORTH
from toolkit.frontier.control import follow
from toolkit.frontier.costmap import reset_clearance, stamp_new_obstacles
from toolkit.frontier.search import buffers, corridor_astar, escape, graph_dijkstra, node_of
from toolkit.frontier.state import Choice, MapView, PlanGraph, Start

#: Fine paths that fail (never expected: the corridor always holds one) are
#: blacklisted and the choice repeated this many times.
_PATH_TRIES = 3

#: A thread's search stamps start again from 0 (its buffers cleared) at a plan that
#: finds them past this, far below the int32 buffers' limit.
_STAMP_LIMIT = 2 ** 30


@njit(cache=True)
def _restart_stamps(scratch, tid):
    """Clear thread ``tid``'s search buffers and corridor marks when its stamps pass
    ``_STAMP_LIMIT`` (a plan takes a few; a long run takes billions)."""
    if scratch.stamps[tid] > _STAMP_LIMIT:
        scratch.fine[tid] = -1
        scratch.graph[tid] = -1
        scratch.mark[tid] = -1
        scratch.stamps[tid] = 0


@njit(cache=True)
def _next_stamp(scratch, tid):
    """A new stamp for one of thread ``tid``'s searches."""
    scratch.stamps[tid] += 1
    return scratch.stamps[tid]


@njit(cache=True)
def blacklist(i, st, cell):
    st.black[i, st.black_next[i]] = cell
    st.black_next[i] = (st.black_next[i] + 1) % st.black.shape[1]
    st.n_black[i] = min(st.n_black[i] + 1, st.black.shape[1])


@njit(cache=True)
def reset_env(em, i, g, robot_map, cap):
    """Start env i's maps (``em``, the ``EnvMaps``) afresh for graph ``g``'s grid:
    nothing known, so no obstacle but the grid's edge (``robot_map``: the oracles keep
    the ground truth's), no traversable cell, and every cell unsearched and unknown."""
    rows = g.rows
    cols = g.cols
    k = g.k
    words = ((rows + 7) >> 3) * ((cols + 7) >> 3)
    if robot_map:
        reset_clearance(em.clear[i], rows, cols, cap)
        em.seen_occ[i, :words] = 0
        em.label[i, :rows * cols] = 0
    if k > 1 or robot_map:
        em.seen_known[i, :words] = 0
        em.seen_searched[i, :words] = 0
    if k > 1:
        bcols = g.bcols
        nb = g.brows * bcols
        if robot_map:
            em.ncomp[i, :nb] = 0
            em.mask_e[i, :nb] = 0
            em.mask_n[i, :nb] = 0
        em.cand[i, :2 * MAX_COMPONENTS * nb] = -1
        for b in range(nb):
            br = b // bcols
            bc = b - br * bcols
            n = (min(br * k + k, rows) - br * k) * (min(bc * k + k, cols) - bc * k)
            em.ucount[i, 2 * b] = n
            em.ucount[i, 2 * b + 1] = n
        em.dirty[i, :nb] = 0
        em.dirty_n[i] = 0


@njit(cache=True)
def graph_search(m, g, geo, w, sr, sc, scratch):
    """Dijkstra over graph ``g`` of map ``m`` from cell (sr, sc) in the calling
    thread's buffers: seeded at the robot's node, or, when the robot stands where the
    costmap is lethal (it has just seen a wall near it, or started there), at the nodes
    an escape through cells at least as clear as its own reaches. Returns (``Start``,
    seeds, nodes settled, the search's ``SearchBuffers``); no seeds: the robot cannot
    leave its cell."""
    tid = numba.get_thread_id()
    k = g.k
    cols = g.cols
    label = g.label
    lethal = m.lethal
    seeds = scratch.seeds[tid, 0]
    seed_dist = scratch.seeds[tid, 1]
    _restart_stamps(scratch, tid)
    cell = sr * cols + sc
    if label[cell] > 0:
        start = Start(sr, sc, -1, lethal)
        seeds[0] = node_of(cell, k, cols, g.bcols, label)
        seed_dist[0] = 0
        n_seeds = 1
    else:
        start = Start(sr, sc, geo.reach[w], min(lethal, m.clear[cell]))
        n_seeds = escape(m, g, start, buffers(scratch.fine[tid], _next_stamp(scratch, tid)), seeds, seed_dist)
    gsearch = buffers(scratch.graph[tid], _next_stamp(scratch, tid))
    settled = 0
    if n_seeds > 0:
        settled = graph_dijkstra(g, seeds, seed_dist, n_seeds, gsearch, scratch.graph[tid][6])
    return start, n_seeds, settled, gsearch


@njit(cache=True)
def attempt_choice(attempt, method, st, i, geo, w, scratch):
    """The frontier kind and the ``Choice`` terms of env i's attempt 0..3 at a choice:
    candidates under min_cost are a last resort (a pass with min_cost 0 keeps the robot
    from stopping beside an unsearched cell); a camera frontier with no candidate left
    falls back to map frontiers (unknown space still holds unsearched cells) before it
    counts as exhausted. Kind -1: no such attempt (map frontier has two)."""
    kind = method if attempt < 2 else 1 - method
    if kind != method and method != CAMERA:
        kind = -1
    hw = geo.half_widths[geo.hw_off[w]:geo.hw_off[w + 1]]
    choice = Choice(st.alpha[i], hw, geo.disc_cells[w], geo.min_cost[w] * ORTH if attempt % 2 == 0 else 1.0,
                    st.black[i], st.n_black[i], geo.black_radius[w], scratch.planes[numba.get_thread_id()])
    return kind, choice


@njit(cache=True)
def plan_env(i, method, m, g, geo, w, sr, sc, st, scratch):
    """Plan for env i from cell (sr, sc) of map ``m`` over graph ``g`` (world w of
    ``geo``) with the calling thread's scratch buffers: write the path to the chosen
    waypoint into ``st.path[i]`` and return (waypoint, path length, path length in
    cells); waypoint -1 when no candidate is reachable. A waypoint given beforehand
    (``st.forced[i]``, a learned selector's) is taken when the search reaches it."""
    tid = numba.get_thread_id()
    k = g.k
    cols = g.cols
    bcols = g.bcols
    brows = g.brows
    label = g.label
    start, n_seeds, settled, gsearch = graph_search(m, g, geo, w, sr, sc, scratch)
    forced = st.forced[i]
    st.forced[i] = -1
    if n_seeds == 0:
        st.stats[i, 0] = -1  # the robot could not leave its cell: its candidates are unknown
        return -1, 0, 0.0
    order = scratch.graph[tid][6]
    dist = gsearch.dist
    parent = gsearch.parent
    per = 1 if k == 1 else MAX_COMPONENTS
    found = False
    wp = -1
    for _ in range(_PATH_TRIES):
        wp = -1
        node = -1
        if forced >= 0:
            fnode = node_of(forced, k, cols, bcols, label) if label[forced] > 0 else -1
            if fnode >= 0 and gsearch.done[fnode] == gsearch.stamp:
                wp, node = forced, fnode
            forced = -1  # a retry chooses by the planner's rule
        for attempt in range(0 if wp >= 0 else 4):
            kind, choice = attempt_choice(attempt, method, st, i, geo, w, scratch)
            if kind >= 0:
                wp, node = choose(kind, m, g, order, settled, dist, choice, st.stats[i])
            if wp >= 0:
                break
        if wp < 0:
            return -1, 0, 0.0
        # The corridor: every node of the blocks around each block of the graph path.
        mstamp = _next_stamp(scratch, tid)
        mark = scratch.mark[tid]
        x = node
        while x >= 0:
            b = x // per
            br = b // bcols
            bc = b - br * bcols
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    if 0 <= br + dr < brows and 0 <= bc + dc < bcols:
                        for a in range(per):
                            mark[((br + dr) * bcols + bc + dc) * per + a] = mstamp
            x = parent[x]
        if corridor_astar(m, g, start, mark, mstamp, wp, buffers(scratch.fine[tid], _next_stamp(scratch, tid))):
            found = True
            break
        blacklist(i, st, wp)
    if not found:
        return -1, 0, 0.0
    fparent = scratch.fine[tid][1]
    length = 0
    x = wp
    while x >= 0:
        length += 1
        x = fparent[x]
    cap = st.path.shape[1]
    # Walk back from the waypoint; keep the first ``cap`` cells from the robot, and
    # count the escape cells at the start and the path's length.
    x = wp
    cells = 0.0
    n_escape = 0
    for j in range(length - 1, -1, -1):
        if j < cap:
            st.path[i, j] = x
        px = fparent[x]
        if px >= 0:
            cells += math.sqrt(2.0) if (px // cols != x // cols and px % cols != x % cols) else 1.0
        x = px
    for j in range(min(length, cap)):
        if label[st.path[i, j]] > 0:
            break
        n_escape += 1
    st.n_escape[i] = n_escape
    st.escape_need[i] = start.need
    st.stats[i, 3] = cells
    return wp, min(length, cap), cells


@njit(cache=True)
def with_lethal(m, lethal, table):
    """Map ``m`` with another lethal clearance and cost table."""
    return MapView(m.mode_gt, m.grids, m.off, m.rows, m.cols, m.res, m.ox, m.oy, m.known, m.occ, m.searched, m.clear,
                   lethal, table)


@njit(cache=True)
def plan_footprint(i, method, m, g, geo, w, sr, sc, st, scratch):
    """``plan_env`` on a graph of map ``m`` built afresh in the calling thread's
    buffers (``Scratch.flabel`` ...), of the cells where the robot itself fits
    (``Geometry.foot``), those nearer a wall than the planners' margin dear
    (``Geometry.foot_table``); the shape of graph ``g``. Returns what ``plan_env`` does."""
    tid = numba.get_thread_id()
    mf = with_lethal(m, geo.foot[w], geo.foot_table[geo.tab_off[w]:geo.tab_off[w + 1]])
    nb = g.brows * g.bcols
    gf = PlanGraph(g.rows, g.cols, g.k, g.brows, g.bcols, scratch.flabel[tid, :g.rows * g.cols],
                   scratch.fncomp[tid, :nb], scratch.fncost[tid, :MAX_COMPONENTS * nb], scratch.fmask_e[tid, :nb],
                   scratch.fmask_n[tid, :nb], scratch.fcand[tid, :2 * MAX_COMPONENTS * nb], scratch.fucount[tid, :2 * nb])
    if g.k == 1:
        label_cells(mf, gf.label)
    else:
        build_graph(mf, gf, scratch.stack[tid])
        rebuild_fronts(mf, gf, np.arange(nb, dtype=np.int32), nb, scratch.rowbuf[tid])
    return plan_env(i, method, mf, gf, geo, w, sr, sc, st, scratch)


@njit(parallel=True, cache=True)
def frontier_actions(p, env, ws, planes, geo, tm, em, st, actions, scratch):
    """Fill ``actions`` (N, 2) with each active env's (v, w) and update its planner
    state ``st`` (``state.PlannerState``) and maps ``em`` (``state.EnvMaps``), by the
    settings ``p`` (``state.Params``); ``env``, ``ws`` and ``planes`` are the sim's
    ``EnvState``, ``WorldArrays`` and ``Planes``, ``geo`` the ``state.Geometry``, ``tm``
    the ``state.Templates``.

    The loop only calls ``act_env``: inside a parallel loop numba 0.68 drops writes
    made through a named tuple's fields, inside a called function it does not."""
    active = env.active
    for i in prange(active.shape[0]):
        if active[i]:
            act_env(i, p, env, ws, planes, geo, tm, em, st, actions, scratch)


@njit(cache=True)
def env_views(i, p, ws, planes, geo, tm, em, scratch, w):
    """Env i's map and planning graph on world w (``MapView``, ``PlanGraph``): rows of
    the sim's ``planes`` and of ``em``, the oracles' from ``tm``."""
    gt = p.mode == GROUND_TRUTH
    rows = ws.rows[w]
    cols = ws.cols[w]
    k = geo.k[w]
    if gt:
        clear = tm.clear[tm.cell_off[w]:tm.cell_off[w + 1]]
    else:
        clear = em.clear[i]
    m = MapView(gt, ws.grids, ws.offset[w], rows, cols, ws.res[w], ws.origin[w, 0], ws.origin[w, 1],
                planes.known[i], planes.occupied[i], planes.searched[i], clear, geo.lethal[w],
                geo.table[geo.tab_off[w]:geo.tab_off[w + 1]])
    if gt:
        b0 = tm.block_off[w]
        b1 = tm.block_off[w + 1]
        label = tm.label[tm.cell_off[w]:tm.cell_off[w + 1]]
        mask_e = tm.mask_e[b0:b1]
        mask_n = tm.mask_n[b0:b1]
        ncost = tm.ncost[MAX_COMPONENTS * b0:MAX_COMPONENTS * b1]
    else:
        label = em.label[i]
        mask_e = em.mask_e[i]
        mask_n = em.mask_n[i]
        ncost = em.ncost[i]
    g = PlanGraph(rows, cols, k, geo.brows[w], geo.bcols[w], label, em.ncomp[i], ncost, mask_e, mask_n, em.cand[i],
                  em.ucount[i])
    return m, g


@njit(cache=True)
def sync_maps(i, p, env, ws, planes, geo, tm, em, scratch, w):
    """Env i's map and planning graph (``env_views``), its maps begun afresh at an
    episode's first step and the costmap brought up to date with the obstacles sensed
    since the last call (every step, so that the follower and the path check see each
    new obstacle; a second call in one step finds none)."""
    m, g = env_views(i, p, ws, planes, geo, tm, em, scratch, w)
    gt = m.mode_gt
    if em.fresh[i]:
        reset_env(em, i, g, not gt, geo.cap[w])
        em.fresh[i] = False
    if not gt:
        a = geo.st_off[w]
        b = geo.st_off[w + 1]
        stamp_new_obstacles(m, g, em, i, geo.st_dr[a:b], geo.st_dc[a:b], geo.st_d[a:b], geo.dirty_reach[w])
    return m, g


@njit(cache=True)
def refresh_graph(m, g, em, i, scratch, reach):
    """Bring env i's planning graph up to date before a search: the dirty blocks of a
    graph coarser than the grid; at k = 1 on the robot's map, the labels of the cells
    within ``reach`` (the inflation radius, cells) of the tiles sensed anew."""
    tid = numba.get_thread_id()
    if g.k > 1:
        mark_knowledge(m, g, em, i)
        rebuild_dirty(m, g, em, i, not m.mode_gt, scratch.stack[tid], scratch.rowbuf[tid])
    elif not m.mode_gt:
        update_labels(m, g.label, em.seen_known[i], em.seen_searched[i], reach)


@njit(cache=True)
def act_env(i, p, env, ws, planes, geo, tm, em, st, actions, scratch):
    """One env's step of ``frontier_actions``."""
    pose = env.pose
    if st.exhausted[i]:
        actions[i, 0] = 0.0
        actions[i, 1] = 0.0
        return
    if st.recover[i] > 0:  # the recovery turn: once round in place, then plan again
        st.recover[i] -= 1
        actions[i, 0] = 0.0
        actions[i, 1] = p.w_max
        return
    w = env.world[i]
    m, g = sync_maps(i, p, env, ws, planes, geo, tm, em, scratch, w)
    rows = m.rows
    cols = m.cols
    res = m.res
    ox = m.ox
    oy = m.oy
    gt = m.mode_gt
    px = pose[i, 0]
    py = pose[i, 1]
    sr = min(max(int(math.floor((py - oy) / res)), 0), rows - 1)
    sc = min(max(int(math.floor((px - ox) / res)), 0), cols - 1)
    wp = st.waypoint
    replan = wp[i] < 0 or st.since_plan[i] >= p.replan or st.forced[i] >= 0
    if not replan:
        r = wp[i] // cols
        c = wp[i] - r * cols
        if math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py) < p.reach:
            replan = True
    if not replan:
        st.deadline[i] -= 1
        if st.deadline[i] <= 0:
            blacklist(i, st, wp[i])
            replan = True
    if not replan:
        clear = m.clear
        tcols = (cols + 7) >> 3
        stop = min(st.path_pos[i] + geo.recheck[w], st.path_len[i])
        for j in range(st.path_pos[i] + 1, stop):
            cell = st.path[i, j]
            need = st.escape_need[i] if j < st.n_escape[i] else st.path_need[i]
            if clear[cell] < need or not gt and not known_free(m.known, m.occ, m.searched, cell // cols, cell % cols,
                                                               tcols):
                replan = True
                break
    if replan:
        st.decisions[i] += 1
        st.since_plan[i] = 0
        st.path_pos[i] = 0
        refresh_graph(m, g, em, i, scratch, geo.dirty_reach[w])
        got, length, cells = plan_env(i, p.method, m, g, geo, w, sr, sc, st, scratch)
        st.path_need[i] = m.lethal
        if got < 0:  # nothing keeping the margin: where the robot itself fits
            got, length, cells = plan_footprint(i, p.method, m, g, geo, w, sr, sc, st, scratch)
            st.path_need[i] = geo.foot[w]
        changed = got != wp[i]
        wp[i] = got
        st.path_len[i] = length
        if got < 0:
            actions[i, 0] = 0.0
            actions[i, 1] = 0.0
            if p.recovery and not st.recovered[i]:
                st.recovered[i] = True
                st.recover[i] = int(math.ceil(2.0 * math.pi / (p.w_max * p.dt))) - 1
                actions[i, 1] = p.w_max
                return
            st.exhausted[i] = True
            st.map_complete[i] = p.method == MAP and st.stats[i, 0] == 0
            return
        st.recovered[i] = False
        if changed:  # a periodic replan to the same waypoint keeps its deadline
            steps = cells * res / (p.deadline_speed * p.v_max) / p.dt
            st.deadline[i] = int(steps) + int(p.deadline_slack)
    st.since_plan[i] += 1
    v, om, pos = follow(m, p, px, py, pose[i, 2], st.path[i], st.path_len[i], st.path_pos[i])
    st.path_pos[i] = pos
    actions[i, 0] = v
    actions[i, 1] = om
