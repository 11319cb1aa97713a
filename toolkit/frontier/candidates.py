"""Candidate waypoints, their utility, and the choice by f = alpha d + (1 - alpha)(1 - u).

- Camera frontier (CFE): traversable cells that are not yet searched and have a searched
  8-neighbour: the unsearched side of the searched region's boundary, where the camera
  is about to look. Utility u: cells within ``utility_radius`` of the candidate that are
  unsearched and not known-occupied, divided by the number of cells in that disc.
- Map frontier (MFE): traversable (known-free) cells with an unknown 4-neighbour.
  Utility u: unknown cells within the radius, over the cells in the disc.
- Every settled (reachable) cell is tested; no clustering or thinning is needed because
  a disc count costs 2R + 1 lookups in row-wise prefix sums.
- Cost d: the Dijkstra path length to the candidate divided by the largest such length
  among the candidates, so d and u both lie in [0, 1]. (``dist`` is in hundredths of
  a cell, see ``grid``; ``min_cost`` too.)
- Candidates closer than ``min_cost`` (the robot is already there) or within
  ``blacklist_radius`` cells (Chebyshev) of a blacklisted waypoint are skipped.
- Ties go to the candidate settled first (the nearer), so choices are deterministic.
"""

import math

import numpy as np
from numba import njit

from toolkit.frontier.grid import ORTH, known_occupied
from toolkit.sim.bits import tile_index

CAMERA = 0
MAP = 1


def disc_half_widths(radius_cells: float) -> np.ndarray:
    """int64 (2R+1,): for row offset dy = -R..R, the largest |dx| with dx² + dy² <= R²."""
    k = int(math.floor(radius_cells))
    dy = np.arange(-k, k + 1)
    return np.floor(np.sqrt(np.maximum(radius_cells**2 - dy**2, 0.0)) + 1e-9).astype(np.int64)


@njit(cache=True)
def utility_prefix(method, known, occ, searched, cols, r0, r1, c0, c1):
    """int32 (r1 - r0, c1 - c0 + 1) row-wise prefix sums of the utility indicator over
    rows r0..r1-1 and columns c0..c1-1 (only the window the candidates' discs touch)."""
    tcols = (cols + 7) >> 3
    pre = np.zeros((r1 - r0, c1 - c0 + 1), np.int32)
    for r in range(r0, r1):
        acc = 0
        for c in range(c0, c1):
            word, mask = tile_index(r, c, tcols)
            if method == CAMERA:
                hit = (searched[word] & mask) == 0 and not known_occupied(known, occ, r, c, tcols)
            else:
                hit = (known[word] & mask) == 0
            if hit:
                acc += 1
            pre[r - r0, c - c0 + 1] = acc
    return pre


@njit(cache=True)
def disc_count(pre, r0, c0, r, c, half_widths):
    """Indicator cells in the disc around (r, c); cells outside the window (and so
    outside the grid) count 0."""
    rows = pre.shape[0]
    cols = pre.shape[1] - 1
    k = half_widths.shape[0] // 2
    total = 0
    for j in range(half_widths.shape[0]):
        rr = r - r0 + j - k
        if rr < 0 or rr >= rows:
            continue
        lo = max(c - c0 - half_widths[j], 0)
        hi = min(c - c0 + half_widths[j], cols - 1)
        if hi >= lo:
            total += pre[rr, hi + 1] - pre[rr, lo]
    return total


@njit(cache=True)
def is_candidate(method, known, occ, searched, rows, cols, r, c):
    """The frontier test of a (traversable) cell for ``method``."""
    tcols = (cols + 7) >> 3
    if method == CAMERA:
        word, mask = tile_index(r, c, tcols)
        if searched[word] & mask:
            return False
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                rr = r + dr
                cc = c + dc
                if (dr != 0 or dc != 0) and 0 <= rr < rows and 0 <= cc < cols:
                    w2, m2 = tile_index(rr, cc, tcols)
                    if searched[w2] & m2:
                        return True
        return False
    for m in range(4):
        rr = r + (1 if m == 0 else -1 if m == 1 else 0)
        cc = c + (1 if m == 2 else -1 if m == 3 else 0)
        if 0 <= rr < rows and 0 <= cc < cols:
            w2, m2 = tile_index(rr, cc, tcols)
            if (known[w2] & m2) == 0:
                return True
    return False


@njit(cache=True)
def choose(method, alpha, known, occ, searched, rows, cols, order, settled, dist, half_widths, disc_cells,
           min_cost, blacklist, n_black, blacklist_radius, out_stats):
    """Index (flat cell) of the chosen waypoint among the settled cells, or -1 when no
    candidate is left. ``out_stats`` receives (candidates, chosen d, chosen u, cost)."""
    n = settled
    rad = half_widths.shape[0] // 2
    r0, r1, c0, c1 = rows, 0, cols, 0
    for j in range(n):
        r = order[j] // cols
        c = order[j] - r * cols
        r0, r1, c0, c1 = min(r0, r), max(r1, r), min(c0, c), max(c1, c)
    r0, c0 = max(r0 - rad, 0), max(c0 - rad, 0)
    r1, c1 = min(r1 + rad + 1, rows), min(c1 + rad + 1, cols)
    pre = utility_prefix(method, known, occ, searched, cols, r0, r1, c0, c1)
    cand = np.empty(n, np.int64)
    util = np.empty(n, np.float64)
    m = 0
    dmax = 0.0
    for j in range(n):
        k = order[j]
        if dist[k] < min_cost:
            continue
        r = k // cols
        c = k - r * cols
        if not is_candidate(method, known, occ, searched, rows, cols, r, c):
            continue
        black = False
        for b in range(n_black):
            br = blacklist[b] // cols
            bc = blacklist[b] - br * cols
            if abs(br - r) <= blacklist_radius and abs(bc - c) <= blacklist_radius:
                black = True
                break
        if black:
            continue
        cand[m] = k
        util[m] = disc_count(pre, r0, c0, r, c, half_widths) / disc_cells
        dmax = max(dmax, dist[k])
        m += 1
    out_stats[0] = m
    if m == 0:
        return -1
    best = -1
    best_f = np.inf
    for j in range(m):
        d = dist[cand[j]] / dmax if dmax > 0 else 0.0
        f = alpha * d + (1.0 - alpha) * (1.0 - util[j])
        if f < best_f:
            best_f = f
            best = j
    out_stats[1] = dist[cand[best]] / dmax if dmax > 0 else 0.0
    out_stats[2] = util[best]
    out_stats[3] = dist[cand[best]] / ORTH
    return cand[best]
