"""Grid geometry kernels: occupancy lookup, disc collision, exact ray traversal, on the
ground truth as a tile plane (``bits``).

Coordinates inside kernels are in cell units: ``gx = (x - origin_x) / res`` along
columns, ``gy = (y - origin_y) / res`` along rows, so cell (r, c) is the unit square
[c, c + 1) x [r, r + 1). Outside the grid counts as occupied.

Ray traversal is Amanatides & Woo's: it visits every cell whose interior the ray
crosses, in order. A ray through a cell corner exactly crosses neither side cell's
interior, so both coordinates step at once there; "blocked" and "hit" mean a ray passes
through an occupied cell's interior.
"""

import math

import numpy as np
from numba import njit

from toolkit.sim.bits import box_mask, tile_index, unsigned


@njit(cache=True, inline="always")
def wall(walls, woff, rows, cols, tcols, r, c):
    """True for an occupied cell of the ground truth (a tile plane, ``bits``, from word
    ``woff``) or one outside the grid."""
    if r < 0 or c < 0 or r >= rows or c >= cols:
        return True
    word, mask = tile_index(r, c, tcols)
    return (walls[woff + word] & mask) != 0


@njit(cache=True)
def disc_collides(walls, woff, rows, cols, gx, gy, radius):
    """True when the disc of ``radius`` (cells) at (gx, gy) overlaps an occupied cell's
    square (touching is not overlapping); ``walls`` is the ground truth as a tile plane
    (``bits``) from word ``woff``."""
    r0 = int(math.floor(gy - radius))
    r1 = int(math.floor(gy + radius))
    c0 = int(math.floor(gx - radius))
    c1 = int(math.floor(gx + radius))
    tcols = (cols + 7) >> 3
    if r0 >= 0 and c0 >= 0 and r1 < rows and c1 < cols:
        # No wall in the disc's bounding box, the usual case, is a word per tile: at
        # 0.1 m cells the box has 64 cells, and the robot moves in a dozen sub-steps.
        hit = np.uint64(0)
        for tr in range(r0 >> 3, (r1 >> 3) + 1):
            ra = max(r0 - 8 * tr, 0)
            rb = min(r1 - 8 * tr, 7)
            for tc in range(c0 >> 3, (c1 >> 3) + 1):
                hit |= walls[woff + tr * tcols + tc] & box_mask(ra, rb, max(c0 - 8 * tc, 0), min(c1 - 8 * tc, 7))
        if hit == 0:
            return False
    r2 = radius * radius
    for r in range(r0, r1 + 1):
        ny = max(r - gy, 0.0, gy - (r + 1))
        for c in range(c0, c1 + 1):
            if wall(walls, woff, rows, cols, tcols, r, c):
                nx = max(c - gx, 0.0, gx - (c + 1))
                if nx * nx + ny * ny < r2:
                    return True
    return False


@njit(cache=True, inline="always")
def _axis_start(g, d):
    """(step, t to the first boundary, t between boundaries) along one axis."""
    cell = math.floor(g)
    if d > 0.0:
        return 1, (cell + 1.0 - g) / d, 1.0 / d
    if d < 0.0:
        return -1, (g - cell) / -d, -1.0 / d
    return 0, math.inf, math.inf


@njit(cache=True)
def cast_ray(walls, woff, rows, cols, tcols, gx, gy, dx, dy, max_t, known, occ):
    """Distance (cells) from (gx, gy) along the unit vector (dx, dy) to the first
    occupied cell or the grid's edge, at most ``max_t``; the robot map (tile planes
    ``known``, ``occ``) learns from the ray: every crossed free cell entered before
    ``max_t`` becomes known, the hit cell known and occupied.

    ``walls`` holds the ground truth as a tile plane (``bits``) from word ``woff``, with
    ``tcols`` tiles per row.
    """
    c = int(math.floor(gx))
    r = int(math.floor(gy))
    sc, tmx, tdx = _axis_start(gx, dx)
    sr, tmy, tdy = _axis_start(gy, dy)
    t = 0.0
    urows = np.uint64(rows)
    ucols = np.uint64(cols)
    while True:
        # One unsigned test per axis (a negative index wraps to a huge one), and
        # unsigned word indices, which numba does not test for wrap-around: a cell
        # visit is a few instructions, and a scan makes thousands.
        if unsigned(r) >= urows or unsigned(c) >= ucols:
            return min(t, max_t)
        word, mask = tile_index(r, c, tcols)
        uword = np.uint64(word)
        known[uword] |= mask
        if walls[np.uint64(woff + word)] & mask:
            occ[uword] |= mask
            return t
        # Next cell crossed: along x, along y, or both exactly through a corner. As
        # selects, not branches: which way a short ray steps next is hard to predict.
        step_x = tmx <= tmy
        step_y = tmy <= tmx
        t = min(tmx, tmy)
        c = c + sc if step_x else c
        tmx = tmx + tdx if step_x else tmx
        r = r + sr if step_y else r
        tmy = tmy + tdy if step_y else tmy
        if t >= max_t:
            return max_t
