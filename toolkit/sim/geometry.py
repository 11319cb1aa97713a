"""Grid geometry kernels: occupancy lookup, disc collision, exact ray traversal.

Coordinates inside kernels are in cell units: ``gx = (x - origin_x) / res`` along
columns, ``gy = (y - origin_y) / res`` along rows, so cell (r, c) is the unit square
[c, c + 1) x [r, r + 1). Outside the grid counts as occupied.

Ray traversal is Amanatides & Woo's: it visits every cell whose interior the ray
crosses, in order. A ray through a cell corner exactly crosses neither side cell's
interior, so both coordinates step at once there; "blocked" and "hit" mean a ray passes
through an occupied cell's interior.
"""

import math

from numba import njit

from toolkit.sim.bits import tile_index


@njit(cache=True, inline="always")
def occupied(grids, off, rows, cols, r, c):
    """True for an occupied ground-truth cell or one outside the grid."""
    if r < 0 or c < 0 or r >= rows or c >= cols:
        return True
    return grids[off + r * cols + c] != 0


@njit(cache=True)
def disc_collides(grids, off, rows, cols, gx, gy, radius):
    """True when the disc of ``radius`` (cells) at (gx, gy) overlaps an occupied cell's
    square (touching is not overlapping)."""
    r0 = int(math.floor(gy - radius))
    r1 = int(math.floor(gy + radius))
    c0 = int(math.floor(gx - radius))
    c1 = int(math.floor(gx + radius))
    r2 = radius * radius
    for r in range(r0, r1 + 1):
        ny = max(r - gy, 0.0, gy - (r + 1))
        for c in range(c0, c1 + 1):
            if occupied(grids, off, rows, cols, r, c):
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
def cast_ray(grids, off, rows, cols, tcols, gx, gy, dx, dy, max_t, known, occ, mark):
    """Distance (cells) from (gx, gy) along the unit vector (dx, dy) to the first
    occupied cell or the grid's edge, at most ``max_t``.

    With ``mark``, the robot map (uint64 tile planes ``known``, ``occ`` with ``tcols``
    tiles per row) learns from the ray: every crossed free cell entered before
    ``max_t`` becomes known, the hit cell known and occupied.
    """
    c = int(math.floor(gx))
    r = int(math.floor(gy))
    sc, tmx, tdx = _axis_start(gx, dx)
    sr, tmy, tdy = _axis_start(gy, dy)
    t = 0.0
    while True:
        if r < 0 or c < 0 or r >= rows or c >= cols:
            return min(t, max_t)
        word, mask = tile_index(r, c, tcols)
        if mark:
            known[word] |= mask
        if grids[off + r * cols + c] != 0:
            if mark:
                occ[word] |= mask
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
