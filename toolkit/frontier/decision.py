"""A planner's decision laid open for a learned selector: each env's candidate
waypoints with their features, the planner's own choice among them, and the choice
handed back (``PlannerState.forced``), so that a policy chooses where the planner goes
and the planner still drives there.

At a decision the kernel does what a plan does up to the choice, on the same maps
(the costmap brought up to date, the planning graph refreshed, the graph search from
the robot, candidates by the planner's attempts: with its ``min_cost``, without, then,
for camera frontier, map frontiers), and writes, per env, up to K candidates:

- ``CANDIDATE_FEATURES`` (float32), from the robot's own maps and pose: the graph path
  length (m) and the same over the longest candidate's (the planner's d), the straight
  line (m) and its bearing in the robot's frame (cos, sin), camera and map utility, the
  costmap clearance (m), the planner's score f = alpha d + (1 - alpha)(1 - u) at the
  ``FEATURE_ALPHAS`` with a flag on each one's best, a flag on the current waypoint;
  with a far radius, the camera and map utility over the 8 x 8 tiles within it
  (``FAR_FEATURES``, ``candidates.far_utilities``): what lies beyond the camera's 5 m;
- its cell (``cells``), a mask (1: a real candidate), the index of the planner's own
  choice at the env's alpha (``expert``) and how many candidates there were (``count``).

More than K candidates are cut to K keeping every candidate that is best at some alpha
in [0, 1] (the lower-left convex hull of the points (d, 1 - u), and the best at the
env's alpha and at each feature alpha with the planner's own tie rule), then the best
by f at the env's alpha. Candidates keep the search's order (nearest first).

An env with nothing to choose (no candidate, the robot cannot leave its cell, it is
exhausted or turning to recover) shows one placeholder (flag ``none``, cell -1): its
choice leaves the planner to its own rules. A choice is a cell for the env's next plan
(``PlannerState.forced``); the next step plans at once, and takes that cell as the
waypoint where the search reaches it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from toolkit.frontier.candidates import far_utilities, gather, utilities
from toolkit.frontier.constants import CAMERA, MAP
from toolkit.frontier.planner import attempt_choice, graph_search, refresh_graph, sync_maps

CANDIDATE_FEATURES = ("path_m", "path_d", "line_m", "bearing_cos", "bearing_sin", "camera_u", "map_u", "clearance_m",
                      "f_025", "f_050", "f_075", "best_025", "best_050", "best_075", "current", "none")
#: The features a far radius adds after ``CANDIDATE_FEATURES`` (``candidate_features``).
FAR_FEATURES = ("camera_u_far", "map_u_far")

#: A decision as a learned selector observes it (``toolkit.rl.decisions``) and a decision
#: dataset stores it: its groups' names, and the features of the whole decision
#: (elapsed fraction of the episode, m² searched so far in hundreds, log(1 +
#: candidates) / 7, 1 where the candidates were cut to K).
CANDIDATES, MASK, DECISION = "candidates", "candidate_mask", "decision"
DECISION_FEATURES = ("elapsed", "searched_100m2", "candidates_log", "cut")
#: What a privileged critic also reads (``selector.privileged_critic``), from the ground
#: truth the robot does not have: the world's reachable area and what of it is not yet
#: searched, in hundreds of m².
PRIVILEGED = "privileged"
PRIVILEGED_FEATURES = ("reachable_100m2", "unsearched_100m2")

#: Who drives to the chosen candidate: the planner's own follower, or ``guide-follower``'s
#: controller over a frontier guide's plan (``SelectorConfig.driver``).
DRIVERS = ("planner", "guide")

#: The alphas of the ``f_*`` and ``best_*`` features.
FEATURE_ALPHAS = (0.25, 0.5, 0.75)
FEATURE_ALPHAS_ARRAY = np.array(FEATURE_ALPHAS)

_F = {name: j for j, name in enumerate(CANDIDATE_FEATURES)}
_F_AT = _F["f_025"]
_BEST_AT = _F["best_025"]
_CURRENT = _F["current"]
_NONE = _F["none"]
_FAR = len(CANDIDATE_FEATURES)


def candidate_features(far_utility: float = 0.0) -> tuple[str, ...]:
    """The features of a candidate, in their order, with a far radius of
    ``far_utility`` m (0: none)."""
    return CANDIDATE_FEATURES + (FAR_FEATURES if far_utility > 0 else ())


@njit(cache=True)
def far_tiles(far_utility, res):
    """The far radius ``far_utility`` (m) in 8 x 8 tiles of ``res`` m cells, to the
    nearest (0: the candidate's tile alone)."""
    return int(math.floor(far_utility / (8.0 * res) + 0.5))


class Decisions(NamedTuple):
    """One decision of N envs over at most K candidates (the module doc)."""

    feats: np.ndarray
    """float32 (N, K, F): F = len(candidate_features(far_utility))."""
    mask: np.ndarray
    """float32 (N, K): 1 for a real candidate (or the placeholder), 0 for padding."""
    cells: np.ndarray
    """int64 (N, K): each candidate's flat cell; -1 for the placeholder and padding."""
    expert: np.ndarray
    """int64 (N,): index of the planner's own choice (0 for the placeholder)."""
    count: np.ndarray
    """int64 (N,): candidates before the cut (0: the placeholder)."""


def allocate(num_envs: int, k: int, far_utility: float = 0.0) -> Decisions:
    """Empty decisions of ``num_envs`` envs over at most ``k`` candidates, with the far
    features of a radius ``far_utility`` m > 0."""
    if k < 1:
        raise ValueError(f"a decision shows at least one candidate, got K = {k}")
    return Decisions(np.zeros((num_envs, k, len(candidate_features(far_utility))), np.float32),
                     np.zeros((num_envs, k), np.float32), np.full((num_envs, k), -1, np.int64),
                     np.zeros(num_envs, np.int64), np.zeros(num_envs, np.int64))


@njit(cache=True)
def best_at(alpha, d, u, n):
    """Index of the least f = alpha d + (1 - alpha)(1 - u) among the first n, the first
    of ties (``candidates.choose``'s rule)."""
    best = -1
    best_f = np.inf
    for j in range(n):
        f = alpha * d[j] + (1.0 - alpha) * (1.0 - u[j])
        if f < best_f:
            best_f = f
            best = j
    return best


@njit(cache=True)
def hull_flags(d, u, n, out):
    """Set ``out[j]`` for every vertex of the lower-left convex hull of the points
    (d, 1 - u) among the first n: the best candidates of some alpha in [0, 1]."""
    v = 1.0 - u[:n]
    order = np.argsort(d[:n] + v * 1e-9, kind="mergesort")
    hull = np.empty(n, np.int64)
    h = 0
    for x in order:
        while h >= 2:
            a = hull[h - 2]
            b = hull[h - 1]
            cross = (d[b] - d[a]) * (v[x] - v[a]) - (v[b] - v[a]) * (d[x] - d[a])
            if cross > 0:
                break
            h -= 1
        hull[h] = x
        h += 1
    lowest = np.inf
    for j in range(h):  # from the nearest, while the hull still descends
        x = hull[j]
        if v[x] < lowest:
            out[x] = True
            lowest = v[x]


@njit(cache=True)
def cut(d, u, n, alpha, expert, cells, cols, spacing, k_max):
    """Indices (ascending) of the ``k_max`` of n candidates a decision shows: the best
    at the env's ``alpha`` (``expert``) and at each feature alpha, the lower-left hull
    (``hull_flags``), then by f at ``alpha`` those at least ``spacing`` cells from every
    one kept (one per stretch of frontier, not a cluster of neighbours), then the rest
    by f."""
    f = np.empty(n)
    for j in range(n):
        f[j] = alpha * d[j] + (1.0 - alpha) * (1.0 - u[j])
    must = np.zeros(n, np.bool_)
    hull_flags(d, u, n, must)
    must[expert] = True
    for q in range(len(FEATURE_ALPHAS_ARRAY)):
        must[best_at(FEATURE_ALPHAS_ARRAY[q], d, u, n)] = True
    by_f = np.argsort(f, kind="mergesort")
    taken = np.zeros(n, np.bool_)
    kept = np.empty(k_max, np.int64)
    kept[0] = expert
    taken[expert] = True
    h = 1
    for x in by_f:  # the other planners' choices and the hull, in order of f
        if h < k_max and must[x] and not taken[x]:
            kept[h] = x
            taken[x] = True
            h += 1
    sep2 = spacing * spacing
    for x in by_f:
        if h >= k_max:
            break
        if taken[x]:
            continue
        r = cells[x] // cols
        c = cells[x] - r * cols
        near = False
        for y in range(h):
            ry = cells[kept[y]] // cols
            cy = cells[kept[y]] - ry * cols
            if (r - ry) ** 2 + (c - cy) ** 2 < sep2:
                near = True
                break
        if not near:
            kept[h] = x
            taken[x] = True
            h += 1
    for x in by_f:
        if h >= k_max:
            break
        if not taken[x]:
            kept[h] = x
            taken[x] = True
            h += 1
    return np.sort(kept)


@njit(cache=True)
def placeholder(i, out):
    """Row i of ``out`` shows the placeholder alone (nothing to choose)."""
    out.mask[i, 0] = 1.0
    out.feats[i, 0, _NONE] = 1.0


@njit(cache=True)
def decide_env(i, p, env, ws, planes, geo, tm, em, st, scratch, spacing, far_m, out):
    """Env i's candidates into row i of ``out`` (``Decisions``; the far features where
    it has their columns, of radius ``far_m`` m)."""
    k_max = out.mask.shape[1]
    out.feats[i] = 0.0
    out.mask[i] = 0.0
    out.cells[i] = -1
    out.expert[i] = 0
    out.count[i] = 0
    if st.exhausted[i] or st.recover[i] > 0:
        placeholder(i, out)
        return
    w = env.world[i]
    m, g = sync_maps(i, p, env, ws, planes, geo, tm, em, scratch, w)
    refresh_graph(m, g, em, i, scratch, geo.dirty_reach[w])
    pose = env.pose
    px, py, yaw = pose[i, 0], pose[i, 1], pose[i, 2]
    res = m.res
    cols = m.cols
    sr = min(max(int(math.floor((py - m.oy) / res)), 0), m.rows - 1)
    sc = min(max(int(math.floor((px - m.ox) / res)), 0), cols - 1)
    _, n_seeds, settled, gs = graph_search(m, g, geo, w, sr, sc, scratch)
    if n_seeds == 0:
        placeholder(i, out)
        return
    order = scratch.graph[numba.get_thread_id()][6]
    cand_cell = np.empty(settled, np.int64)
    cand_node = np.empty(settled, np.int64)
    n = 0
    for attempt in range(4):
        kind, choice = attempt_choice(attempt, p.method, st, i, geo, w, scratch)
        if kind >= 0:
            n = gather(kind, m, g, order, settled, gs.dist, choice, cand_cell, cand_node)
            if n > 0:
                break
    if n == 0:
        placeholder(i, out)
        return
    hw = choice.half_widths
    u_cam = np.empty(n)
    u_map = np.empty(n)
    utilities(CAMERA, m, g, cand_node, n, hw, choice.disc_cells, u_cam)
    utilities(MAP, m, g, cand_node, n, hw, choice.disc_cells, u_map)
    u = u_cam if kind == CAMERA else u_map
    dmax = 0.0
    for j in range(n):
        dmax = max(dmax, gs.dist[cand_node[j]])
    d = np.empty(n)
    for j in range(n):
        d[j] = gs.dist[cand_node[j]] / dmax if dmax > 0 else 0.0
    expert = best_at(st.alpha[i], d, u, n)
    keep = np.arange(n)
    n_keep = n
    if n > k_max:
        keep = cut(d, u, n, st.alpha[i], expert, cand_cell, cols, spacing / res, k_max)
        n_keep = k_max
    best = np.empty(len(FEATURE_ALPHAS_ARRAY), np.int64)
    for q in range(len(FEATURE_ALPHAS_ARRAY)):
        best[q] = best_at(FEATURE_ALPHAS_ARRAY[q], d, u, n)
    far = out.feats.shape[2] > _FAR
    far_cam = np.empty(n_keep if far else 0)
    far_map = np.empty(n_keep if far else 0)
    if far:
        kept_cells = np.empty(n_keep, np.int64)
        for s in range(n_keep):
            kept_cells[s] = cand_cell[keep[s]]
        far_utilities(m, kept_cells, n_keep, far_tiles(far_m, res), far_cam, far_map)
    wr = st.waypoint[i] // cols if st.waypoint[i] >= 0 else -10
    wc = st.waypoint[i] - wr * cols if st.waypoint[i] >= 0 else -10
    f = out.feats[i]
    for s in range(n_keep):
        j = keep[s]
        cell = cand_cell[j]
        r = cell // cols
        c = cell - r * cols
        dx = m.ox + (c + 0.5) * res - px
        dy = m.oy + (r + 0.5) * res - py
        bearing = math.atan2(dy, dx) - yaw
        f[s, 0] = gs.dist[cand_node[j]] * res / 100.0
        f[s, 1] = d[j]
        f[s, 2] = math.hypot(dx, dy)
        f[s, 3] = math.cos(bearing)
        f[s, 4] = math.sin(bearing)
        f[s, 5] = u_cam[j]
        f[s, 6] = u_map[j]
        f[s, 7] = m.clear[cell] * res
        for q in range(len(FEATURE_ALPHAS_ARRAY)):
            fa = FEATURE_ALPHAS_ARRAY[q]
            f[s, _F_AT + q] = fa * d[j] + (1.0 - fa) * (1.0 - u[j])
            f[s, _BEST_AT + q] = 1.0 if best[q] == j else 0.0
        f[s, _CURRENT] = 1.0 if abs(r - wr) <= 1 and abs(c - wc) <= 1 else 0.0
        if far:
            f[s, _FAR] = far_cam[s]
            f[s, _FAR + 1] = far_map[s]
        out.cells[i, s] = cell
        out.mask[i, s] = 1.0
        if j == expert:
            out.expert[i] = s
    out.count[i] = n


@njit(parallel=True, cache=True)
def decide(p, env, ws, planes, geo, tm, em, st, scratch, rows, spacing, far_m, out):
    """Every env of ``rows`` (bool (N,)) that is active: its decision into ``out``."""
    active = env.active
    for i in prange(active.shape[0]):
        if rows[i] and active[i]:
            decide_env(i, p, env, ws, planes, geo, tm, em, st, scratch, spacing, far_m, out)


def decide_rows(policy, sim, rows: np.ndarray, out: Decisions, spacing: float = 2.0,
                far_utility: float = 0.0) -> Decisions:
    """The decisions of ``policy`` (a ``FrontierPolicy`` driving ``sim``) for the envs
    of ``rows`` (bool (N,)) into ``out`` (``spacing``, m: see ``cut``; ``out`` allocated
    with the far radius ``far_utility`` m); other rows keep what they held."""
    decide(*policy.kernel_args(sim), np.ascontiguousarray(rows, np.bool_), float(spacing), float(far_utility), out)
    return out


def force(policy, out: Decisions, rows: np.ndarray, picks: np.ndarray) -> None:
    """Hand the choices ``picks`` (int (N,), indices into each row's candidates) of the
    envs of ``rows`` to ``policy``'s next plans (``PlannerState.forced``)."""
    ids = np.flatnonzero(rows)
    policy.state.forced[ids] = out.cells[ids, np.asarray(picks, np.int64)[ids]]
