"""Candidate waypoints, their utility, and the choice by f = alpha d + (1 - alpha)(1 - u).

- Camera frontier (CFE): traversable cells on the boundary of the searched region
  (``blocks.is_candidate``), where the camera is about to look. Utility u: cells within
  ``utility_radius`` of the candidate that are unsearched and not known-occupied,
  divided by the number of cells in that disc.
- Map frontier (MFE): traversable cells with an unknown 4-neighbour. Utility u:
  unknown cells within the radius, over the cells in the disc.
- One candidate per node of the planning graph (a cell when k = 1, else the most clear
  candidate cell of a block's component) and utilities counted per block: at k = 1
  exactly the per-cell definitions; finer grids count blocks whose centres lie in the
  disc. A disc count costs 2R + 1 lookups in row-wise prefix sums.
- Cost d: the node's graph distance divided by the largest such distance among the
  candidates, so d and u both lie in [0, 1] (``dist`` in hundredths of a fine cell,
  ``min_cost`` too).
- Candidates closer than ``min_cost`` (the robot is already there) or within
  ``blacklist_radius`` cells (Chebyshev) of a blacklisted waypoint are skipped.
- Ties go to the candidate settled first (the nearer), so choices are deterministic.
- Far utilities (``far_utilities``, a learned selector's features): the same two
  counts over a square of whole 8 x 8 tiles about the candidate's, what lies well
  beyond the camera's reach of it.
"""

import math

import numpy as np
from numba import njit

from toolkit.frontier.blocks import candidate_plane, grid_valid, utility_bits, utility_cell
from toolkit.frontier.constants import CAMERA, MAP, MAX_COMPONENTS
from toolkit.sim.bits import box_mask, popcount, tile_index


def disc_half_widths(radius_cells: float) -> np.ndarray:
    """int64 (2R+1,): for row offset dy = -R..R, the largest |dx| with dx² + dy² <= R²."""
    k = int(math.floor(radius_cells))
    dy = np.arange(-k, k + 1)
    return np.floor(np.sqrt(np.maximum(radius_cells**2 - dy**2, 0.0)) + 1e-9).astype(np.int64)


@njit(cache=True)
def utility_prefix(method, m, g, r0, r1, c0, c1):
    """int32 (r1 - r0, c1 - c0 + 1) row-wise prefix sums of the utility count over
    block rows r0..r1-1 and columns c0..c1-1 of graph ``g`` (only the window the
    candidates' discs touch): per cell of map ``m`` (k = 1) the indicator
    ``utility_cell``, else ``g.ucount``."""
    known = m.known
    occ = m.occ
    searched = m.searched
    ucount = g.ucount
    k = g.k
    bcols = g.bcols
    tcols = (m.cols + 7) >> 3
    pre = np.zeros((r1 - r0, c1 - c0 + 1), np.int32)
    for r in range(r0, r1):
        acc = 0
        for c in range(c0, c1):
            if k == 1:
                word, bit = tile_index(r, c, tcols)
                if utility_cell(method, known[word], occ[word], searched[word], bit):
                    acc += 1
            else:
                acc += int(ucount[2 * (r * bcols + c) + method])
            pre[r - r0, c - c0 + 1] = acc
    return pre


@njit(cache=True)
def disc_count(pre, r0, c0, r, c, half_widths):
    """Counted cells in the disc around block (r, c); blocks outside the window (and
    so outside the grid) count 0."""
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
def gather(method, m, g, order, settled, dist, choice, cand_cell, cand_node):
    """The candidates of ``method`` among the first ``settled`` nodes of the graph
    search's ``order`` (distances ``dist``) on map ``m`` and graph ``g``, by the terms of
    ``choice`` (a ``Choice``): their cells and nodes into ``cand_cell`` and
    ``cand_node`` (settled order, at least ``settled`` long); returns their number."""
    k = g.k
    rows = m.rows
    cols = m.cols
    cand = g.cand
    min_cost = choice.min_cost
    blacklist = choice.black
    n_black = choice.n_black
    blacklist_radius = choice.black_radius
    plane = choice.planes[1]
    tcols = (cols + 7) >> 3
    if k == 1:  # every cell's frontier test at once, by whole words
        grid_valid(rows, cols, choice.planes[0])
        candidate_plane(method, m.known, m.occ, m.searched, rows, cols, choice.planes[0], choice.planes[2:4], plane)
    black_r = np.empty(n_black, np.int64)  # once per gather, not once per candidate
    black_c = np.empty(n_black, np.int64)
    for b in range(n_black):
        black_r[b] = blacklist[b] // cols
        black_c[b] = blacklist[b] - black_r[b] * cols
    n = 0
    for j in range(settled):
        x = order[j]
        if dist[x] < min_cost:
            continue
        # the node's candidate cell: at k = 1 the cell itself where ``plane`` holds it
        # (written out: a helper taking the arrays kept their reference counts per node)
        if k == 1:
            r = x // cols
            word, bit = tile_index(r, x - r * cols, tcols)
            if plane[word] & bit == 0:
                continue
            cell = x
        else:
            cell = cand[2 * x + method]
            if cell < 0:
                continue
        if n_black > 0:
            r = cell // cols
            c = cell - r * cols
            black = False
            for b in range(n_black):
                if abs(black_r[b] - r) <= blacklist_radius and abs(black_c[b] - c) <= blacklist_radius:
                    black = True
                    break
            if black:
                continue
        cand_cell[n] = cell
        cand_node[n] = x
        n += 1
    return n


@njit(cache=True)
def utilities(method, m, g, cand_node, n, half_widths, disc_cells, out):
    """The utility of ``method`` of each of the first ``n`` candidate nodes
    (``gather``) into ``out[:n]``: counted cells in the disc (``half_widths``) over
    ``disc_cells``."""
    per = 1 if g.k == 1 else MAX_COMPONENTS
    bcols = g.bcols
    brows = g.brows
    rad = half_widths.shape[0] // 2
    r0, r1, c0, c1 = brows, 0, bcols, 0
    for j in range(n):
        b = cand_node[j] // per
        br = b // bcols
        bc = b - br * bcols
        r0, r1, c0, c1 = min(r0, br), max(r1, br), min(c0, bc), max(c1, bc)
    r0, c0 = max(r0 - rad, 0), max(c0 - rad, 0)
    r1, c1 = min(r1 + rad + 1, brows), min(c1 + rad + 1, bcols)
    pre = utility_prefix(method, m, g, r0, r1, c0, c1)
    for j in range(n):
        b = cand_node[j] // per
        br = b // bcols
        out[j] = disc_count(pre, r0, c0, br, b - br * bcols, half_widths) / disc_cells


@njit(cache=True)
def far_utilities(m, cells, n, far_tiles, out_cam, out_map):
    """The camera and map utility of each of the first n candidate cells (flat) of map
    ``m`` over the tiles within ``far_tiles`` tiles (Chebyshev) of the candidate's own,
    those inside the grid: the share of their cells that count for the camera
    (``utility_bits``: unsearched, not known occupied) into ``out_cam[:n]`` and for the
    map (unknown) into ``out_map[:n]``. Whole words: one popcount per tile and count."""
    rows = m.rows
    cols = m.cols
    trows = (rows + 7) >> 3
    tcols = (cols + 7) >> 3
    known = m.known
    occ = m.occ
    searched = m.searched
    for j in range(n):
        r = cells[j] // cols
        tr = r >> 3
        tc = (cells[j] - r * cols) >> 3
        n_cam = 0
        n_map = 0
        n_cells = 0
        for a in range(max(tr - far_tiles, 0), min(tr + far_tiles + 1, trows)):
            last_row = min(8, rows - 8 * a) - 1
            for b in range(max(tc - far_tiles, 0), min(tc + far_tiles + 1, tcols)):
                inside = box_mask(0, last_row, 0, min(8, cols - 8 * b) - 1)  # an edge tile's cells in the grid
                w = a * tcols + b
                n_cam += popcount(utility_bits(CAMERA, known[w], occ[w], searched[w]) & inside)
                n_map += popcount(utility_bits(MAP, known[w], occ[w], searched[w]) & inside)
                n_cells += popcount(inside)
        out_cam[j] = n_cam / n_cells
        out_map[j] = n_map / n_cells


@njit(cache=True)
def choose(method, m, g, order, settled, dist, choice, out_stats):
    """(cell, node) of the chosen waypoint among the candidates (``gather``), by the
    terms of ``choice`` (a ``Choice``), or (-1, -1) when no candidate is left.
    ``out_stats`` receives (candidates, chosen d, chosen u)."""
    cand_cell = np.empty(settled, np.int64)
    cand_node = np.empty(settled, np.int64)
    n = gather(method, m, g, order, settled, dist, choice, cand_cell, cand_node)
    out_stats[0] = n
    if n == 0:
        return -1, -1
    u = np.empty(n)
    utilities(method, m, g, cand_node, n, choice.half_widths, choice.disc_cells, u)
    alpha = choice.alpha
    dmax = 0.0
    for j in range(n):
        dmax = max(dmax, dist[cand_node[j]])
    best = -1
    best_f = np.inf
    for j in range(n):
        d = dist[cand_node[j]] / dmax if dmax > 0 else 0.0
        f = alpha * d + (1.0 - alpha) * (1.0 - u[j])
        if f < best_f:
            best_f = f
            best = j
    out_stats[1] = dist[cand_node[best]] / dmax if dmax > 0 else 0.0
    out_stats[2] = u[best]
    return cand_cell[best], cand_node[best]
