"""The planners' inflation costmap, in the ROS navigation convention (Nav2's inflation
layer), at any grid resolution.

``clear[k]`` (float32, cells) is the distance from the centre of cell k to the nearest
obstacle cell's square: known-occupied cells of the robot map (the ground truth's
occupied cells for the oracles), and outside the grid, which counts as occupied. It is
capped at the inflation radius: only nearer obstacles matter. Obstacle squares, not
centres, because the simulator collides the robot disc with cell squares.

- **Lethal**: ``clear < lethal`` = (robot radius + clearance) / res: a robot centred
  there would overlap an obstacle or pass it by less than the clearance. A doorway
  is passable when some cell centre in it keeps that distance from both jambs.
- **Inflation cost**: from the lethal distance out to the inflation radius,
  ``q = exp(-factor * (d - lethal))`` (d in metres, ``factor`` the cost-scaling factor
  in 1/m), in hundredths (100 at the lethal edge, falling towards 0); 0 beyond. A step
  into a cell costs its length times (1 + q / 100), so paths keep to the middle of
  corridors and doorways without closing any that the robot fits through.

The robot map only gains obstacles during an episode (a LiDAR hit is never cleared),
so ``clear`` is kept per env and updated by stamping each new obstacle's disc of
offsets (exact square distances) into it: the cost of an update is that of the new
obstacles, whatever the grid's size.
"""

import math

import numpy as np
from numba import njit

from toolkit.frontier.constants import Q_STEPS
from toolkit.sim.bits import tile_index


def stamp_offsets(cap_cells: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dr, dc) int64 and d float32 of every cell whose centre lies less than
    ``cap_cells`` from the square of cell (0, 0): d = hypot(max(|dr| - 1/2, 0),
    max(|dc| - 1/2, 0)) cells (0 for the cell itself)."""
    k = int(math.ceil(cap_cells + 0.5))
    r = np.arange(-k, k + 1)
    dr, dc = np.meshgrid(r, r, indexing="ij")
    d = np.hypot(np.maximum(np.abs(dr) - 0.5, 0.0), np.maximum(np.abs(dc) - 0.5, 0.0))
    keep = d < cap_cells
    return dr[keep].astype(np.int64), dc[keep].astype(np.int64), d[keep].astype(np.float32)


#: Inflation cost (hundredths) of a cell a retried plan may cross, where the robot fits
#: but nearer a wall than the planners' margin: a step there costs 1 + Q_NARROW / 100
#: times its length (a label at k = 1 is 1 + the cost, in a byte).
Q_NARROW = 200


def cost_table(lethal_cells: float, cap_cells: float, factor_per_m: float, res: float,
               margin_cells: float | None = None) -> np.ndarray:
    """int64 (ceil(max(cap, margin) * Q_STEPS) + 1,): the inflation cost q (hundredths)
    of a cell whose clearance lies in [j, j + 1) / Q_STEPS cells:
    round(100 exp(-factor (d - margin))) for margin <= d < cap (d taken at the bin's
    lower edge, the dearer end), 0 from the cap on; ``margin`` (default the lethal
    distance) above the lethal distance makes the cells between them cost ``Q_NARROW``
    (a retried plan at the robot's footprint). Lethal bins hold the cost of the
    lowest traversable bin (never entered)."""
    margin = lethal_cells if margin_cells is None else max(margin_cells, lethal_cells)
    top = max(cap_cells, margin)
    n = int(math.ceil(top * Q_STEPS)) + 1
    d = np.arange(n) / Q_STEPS
    q = np.round(100.0 * np.exp(-factor_per_m * res * np.maximum(d - margin, 0.0)))
    q[d < margin] = Q_NARROW if margin > lethal_cells else 100
    q[d >= top] = 0
    return q.astype(np.int64)


@njit(cache=True, inline="always")
def cell_cost(clear, k, table):
    """Inflation cost q (hundredths) of cell k (see ``cost_table``)."""
    j = int(clear[k] * Q_STEPS)
    return table[min(j, table.shape[0] - 1)]


@njit(cache=True)
def reset_clearance(clear, rows, cols, cap):
    """``clear[:rows*cols]`` = distance to outside the grid (the nearest edge), capped:
    a cell's centre lies ``min(r, c, rows-1-r, cols-1-c) + 1/2`` cells from the edge."""
    for r in range(rows):
        er = min(r, rows - 1 - r)
        for c in range(cols):
            e = min(er, c, cols - 1 - c) + 0.5
            clear[r * cols + c] = min(e, cap)


@njit(cache=True)
def stamp(clear, rows, cols, r, c, st_dr, st_dc, st_d):
    """Lower ``clear`` around a new obstacle at (r, c) to the distances to its square."""
    for j in range(st_dr.shape[0]):
        rr = r + st_dr[j]
        cc = c + st_dc[j]
        if 0 <= rr < rows and 0 <= cc < cols:
            kk = rr * cols + cc
            if st_d[j] < clear[kk]:
                clear[kk] = st_d[j]


@njit(cache=True)
def stamp_grid(grids, off, rows, cols, clear, cap, st_dr, st_dc, st_d):
    """The ground truth's ``clear`` (oracles): every occupied cell with a free
    8-neighbour stamped (inner cells of a wall are never nearer than its surface, and
    are set to 0 themselves)."""
    reset_clearance(clear, rows, cols, cap)
    for r in range(rows):
        for c in range(cols):
            if grids[off + r * cols + c] == 0:
                continue
            clear[r * cols + c] = 0.0
            surface = False
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    rr = r + dr
                    cc = c + dc
                    if 0 <= rr < rows and 0 <= cc < cols and grids[off + rr * cols + cc] == 0:
                        surface = True
            if surface:
                stamp(clear, rows, cols, r, c, st_dr, st_dc, st_d)


@njit(cache=True)
def stamp_new_obstacles(m, g, em, i, st_dr, st_dc, st_d, reach):
    """Stamp (offsets ``st_dr``, ``st_dc``, ``st_d``) into ``m.clear`` every cell set in
    ``m.occ`` but not in env i's ``em.seen_occ`` (uint64 tile planes), then record it as
    seen. Where the planning graph ``g`` has blocks of k > 1 cells, those within
    ``reach`` cells of a new obstacle are added to env i's dirty list (``em``, the
    ``EnvMaps``). Returns the new obstacles."""
    rows, cols, occ, clear = m.rows, m.cols, m.occ, m.clear
    seen_occ = em.seen_occ[i]
    dirty, dirty_list, dirty_n = em.dirty[i], em.dirty_list[i], em.dirty_n
    tcols = (cols + 7) >> 3
    trows = (rows + 7) >> 3
    found = 0
    for word in range(trows * tcols):
        new = occ[word] & ~seen_occ[word]
        if new == 0:
            continue
        seen_occ[word] |= new
        tr = word // tcols
        tc = word - tr * tcols
        for bit in range(64):
            if (new >> np.uint64(bit)) & np.uint64(1):
                r = tr * 8 + (bit >> 3)
                c = tc * 8 + (bit & 7)
                stamp(clear, rows, cols, r, c, st_dr, st_dc, st_d)
                found += 1
                if g.k > 1:
                    mark_blocks(dirty, dirty_list, dirty_n, i, g, r - reach, r + reach, c - reach, c + reach,
                                DIRTY_FRONT | DIRTY_GRAPH)
    return found


#: ``dirty`` flags of a block: its candidates and utility need rebuilding (``DIRTY_FRONT``),
#: and its graph too (``DIRTY_GRAPH``).
DIRTY_FRONT = 1
DIRTY_GRAPH = 2


@njit(cache=True, inline="always")
def mark_blocks(dirty, dirty_list, dirty_n, i, g, r0, r1, c0, c1, flags):
    """Add the blocks of graph ``g`` overlapping cells rows r0..r1, cols c0..c1
    (clipped) to env i's dirty list (its rows of ``EnvMaps.dirty`` (uint8 flags) and
    ``dirty_list`` (int32), and ``dirty_n``, (N,) counts) once each, with ``flags``."""
    k = g.k
    r0 = max(r0, 0)
    c0 = max(c0, 0)
    r1 = min(r1, g.rows - 1)
    c1 = min(c1, g.cols - 1)
    if r1 < r0 or c1 < c0:
        return
    for br in range(r0 // k, r1 // k + 1):
        for bc in range(c0 // k, c1 // k + 1):
            b = br * g.bcols + bc
            if dirty[b] == 0:
                dirty_list[dirty_n[i]] = b
                dirty_n[i] += 1
            dirty[b] |= flags


@njit(cache=True, inline="always")
def _suspect(known, occ, rows, cols, r, c, tcols):
    """An unknown cell beside a known-occupied one: likely more of that obstacle (a
    36-beam LiDAR leaves gaps in a surface at fine resolutions)."""
    word, mask = tile_index(r, c, tcols)
    if known[word] & mask:
        return False
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            rr = r + dr
            cc = c + dc
            if 0 <= rr < rows and 0 <= cc < cols:
                w2, m2 = tile_index(rr, cc, tcols)
                if occ[w2] & m2:
                    return True
    return False


# Inlined: the follower calls it for every sample of its segments and sub-steps, and a
# call passes the whole MapView.
@njit(cache=True, inline="always")
def point_clear(m, px, py, need, suspects, unseen=False):
    """True when the disc of ``need`` metres at world point (px, py) overlaps no obstacle
    square of map ``m`` (a ``MapView``): occupied ground truth with ``m.mode_gt``; else
    known-occupied cells, and with ``suspects`` the unknown cells beside them
    (``_suspect``); outside the grid is occupied. With ``unseen``, the squares are
    instead those of the cells neither the LiDAR nor the camera has seen.

    ``clear`` answers first where it can (not for ``unseen``): the point lies
    |p - centre| from its cell's centre, so it keeps clear - |p - centre| from the
    obstacles ``clear`` holds (and sqrt 2 cells less from the suspects beside them);
    otherwise the squares within ``need`` are tested one by one.
    """
    rows = m.rows
    cols = m.cols
    res = m.res
    mode_gt = m.mode_gt
    gx = (px - m.ox) / res
    gy = (py - m.oy) / res
    n = need / res
    r = int(math.floor(gy))
    c = int(math.floor(gx))
    if r < 0 or c < 0 or r >= rows or c >= cols:
        return False
    if not unseen:
        slack = m.clear[r * cols + c] - math.hypot(gx - (c + 0.5), gy - (r + 0.5))
        if slack - (math.sqrt(2.0) if suspects and not mode_gt else 0.0) >= n:
            return True
    tcols = (cols + 7) >> 3
    n2 = n * n
    for rr in range(int(math.floor(gy - n)), int(math.floor(gy + n)) + 1):
        ny = max(rr - gy, 0.0, gy - (rr + 1))
        for cc in range(int(math.floor(gx - n)), int(math.floor(gx + n)) + 1):
            nx = max(cc - gx, 0.0, gx - (cc + 1))
            if nx * nx + ny * ny >= n2:
                continue
            if rr < 0 or cc < 0 or rr >= rows or cc >= cols:
                return False
            if unseen:
                word, mask = tile_index(rr, cc, tcols)
                if not (m.known[word] | m.searched[word]) & mask:
                    return False
            elif mode_gt:
                if m.grids[m.off + rr * cols + cc] != 0:
                    return False
            else:
                word, mask = tile_index(rr, cc, tcols)
                if m.occ[word] & mask or suspects and _suspect(m.known, m.occ, rows, cols, rr, cc, tcols):
                    return False
    return True
