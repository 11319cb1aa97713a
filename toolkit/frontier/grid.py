"""Traversable space and geodesic costs for the planners.

Traversable (robot map): a known-free cell none of whose footprint cells is
known-occupied, where the footprint is ``disc_footprint(robot_radius + margin)``: at
0.5 m cells and a 0.1 m margin, the 3 x 3 neighbourhood, so the robot's centre keeps
at least 0.75 m from any wall it has seen. Oracle planners use the ground truth instead
(free, footprint free). Outside the grid is never traversable.

Costs come from one Dijkstra from the robot's cell over traversable cells, 8-connected
(steps of 1 and sqrt 2 cells; a diagonal step needs both side cells traversable), which
gives the same lengths as A* to every candidate at once.
"""


import numpy as np
from numba import njit

from toolkit.sim.bits import tile_index

#: Modes: plan on the robot's LiDAR map, or on the ground truth (oracles).
ROBOT_MAP = 0
GROUND_TRUTH = 1

_DR = np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=np.int64)
_DC = np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=np.int64)


@njit(cache=True, inline="always")
def known_occupied(known, occ, r, c, tcols):
    word, mask = tile_index(r, c, tcols)
    return (known[word] & mask) != 0 and (occ[word] & mask) != 0


@njit(cache=True, inline="always")
def known_free(known, occ, r, c, tcols):
    word, mask = tile_index(r, c, tcols)
    return (known[word] & mask) != 0 and (occ[word] & mask) == 0


@njit(cache=True, inline="always")
def traversable(mode, grids, off, rows, cols, known, occ, r, c, foot_dr, foot_dc):
    """True when the robot may plan through cell (r, c) (see the module doc)."""
    if r < 0 or c < 0 or r >= rows or c >= cols:
        return False
    tcols = (cols + 7) >> 3
    if mode == GROUND_TRUTH:
        if grids[off + r * cols + c] != 0:
            return False
    elif not known_free(known, occ, r, c, tcols):
        return False
    for k in range(foot_dr.shape[0]):
        rr = r + foot_dr[k]
        cc = c + foot_dc[k]
        if rr < 0 or cc < 0 or rr >= rows or cc >= cols:
            return False
        if mode == GROUND_TRUTH:
            if grids[off + rr * cols + cc] != 0:
                return False
        elif known_occupied(known, occ, rr, cc, tcols):
            return False
    return True


@njit(cache=True)
def traversable_map(mode, grids, off, rows, cols, known, occ, foot_dr, foot_dc, trav):
    """Fill ``trav[:rows*cols]`` with ``traversable`` of every cell (about 1 ms for
    600 x 600 cells: cheaper than memoising inside the search)."""
    for r in range(rows):
        for c in range(cols):
            trav[r * cols + c] = traversable(mode, grids, off, rows, cols, known, occ, r, c, foot_dr, foot_dc)


#: Edge costs in hundredths of a cell: 100 along an axis, 141 diagonally (sqrt 2 to
#: 0.03 %). Integer costs let a ring of buckets replace the heap (Dial's algorithm).
ORTH = 100
DIAG = 141
_RING = DIAG + 1


@njit(cache=True, inline="always")
def _unlink(head, nxt, prv, k, b):
    if prv[k] >= 0:
        nxt[prv[k]] = nxt[k]
    else:
        head[b] = nxt[k]
    if nxt[k] >= 0:
        prv[nxt[k]] = prv[k]


@njit(cache=True)
def dijkstra(mode, grids, off, rows, cols, known, occ, sr, sc, trav, dist, parent, order, seen, done, nxt, prv, stamp):
    """Geodesic distances from (sr, sc) over the cells ``trav`` marks traversable, in
    hundredths of a cell.

    The buffers (one thread's, over the largest world's cells) are reused by every plan
    without clearing: ``dist[k]`` and ``parent[k]`` count only where ``seen[k] == stamp``
    (else the distance is infinite) and ``done[k] == stamp`` marks settled cells; each
    plan brings a new stamp. ``order[:n]`` lists the settled cells by distance; returns
    n. The start cell is allowed even when not traversable (the robot may stand close to
    a wall it has just seen), and then from it any known-free side neighbour, so the
    robot can always step back into traversable space; from a traversable start only
    traversable cells are entered. Ties settle last-in first.
    """
    tcols = (cols + 7) >> 3
    head = np.full(_RING, -1, np.int64)
    start = sr * cols + sc
    dist[start] = 0
    parent[start] = -1
    seen[start] = stamp
    nxt[start] = -1
    prv[start] = -1
    head[0] = start
    queued = 1
    cur = 0
    settled = 0
    while queued > 0:
        while head[cur % _RING] < 0:
            cur += 1
        b = cur % _RING
        k = head[b]
        _unlink(head, nxt, prv, k, b)
        queued -= 1
        done[k] = stamp
        order[settled] = k
        settled += 1
        d = dist[k]
        r = k // cols
        c = k - r * cols
        for m in range(8):
            rr = r + _DR[m]
            cc = c + _DC[m]
            if rr < 0 or cc < 0 or rr >= rows or cc >= cols:
                continue
            kk = rr * cols + cc
            if done[kk] == stamp:
                continue
            if k == start and m < 4 and not trav[start]:
                ok = known_free(known, occ, rr, cc, tcols) if mode == ROBOT_MAP else grids[off + kk] == 0
            else:
                ok = trav[kk] and (m < 4 or (trav[r * cols + cc] and trav[rr * cols + c]))  # no corner cutting
            if not ok:
                continue
            nd = d + (DIAG if m >= 4 else ORTH)
            if seen[kk] == stamp:
                if nd >= dist[kk]:
                    continue
                _unlink(head, nxt, prv, kk, dist[kk] % _RING)
                queued -= 1
            seen[kk] = stamp
            dist[kk] = nd
            parent[kk] = k
            nb = nd % _RING
            prv[kk] = -1
            nxt[kk] = head[nb]
            if head[nb] >= 0:
                prv[head[nb]] = kk
            head[nb] = kk
            queued += 1
    return settled
