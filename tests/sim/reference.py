"""Slow plain-Python references for the simulator's geometry, written from the
definitions (not the kernels' algorithms): a ray or segment is blocked by an occupied
cell when it passes through the cell's open interior."""

import math

import numpy as np


def open_square_interval(px, py, dx, dy, r, c):
    """Parameter interval (t0, t1) where p + t d lies inside the open unit square of
    cell (r, c), or None."""
    lo, hi = -math.inf, math.inf
    for p, d, a in ((px, dx, c), (py, dy, r)):
        if d == 0.0:
            if not (a < p < a + 1):
                return None
            continue
        t0, t1 = (a - p) / d, (a + 1 - p) / d
        if t0 > t1:
            t0, t1 = t1, t0
        lo, hi = max(lo, t0), min(hi, t1)
    return (lo, hi) if lo < hi else None


def ray_hit(grid, px, py, dx, dy, max_t):
    """(distance, hit cell or None) of a ray in cell units; the grid's edge stops it."""
    rows, cols = grid.shape
    best, cell = max_t, None
    # leaving the grid rectangle
    for p, d, n in ((px, dx, cols), (py, dy, rows)):
        if d > 0:
            best = min(best, (n - p) / d)
        elif d < 0:
            best = min(best, -p / d)
    for r, c in zip(*np.nonzero(grid)):
        iv = open_square_interval(px, py, dx, dy, r, c)
        if iv and iv[1] > 0:
            t = max(iv[0], 0.0)
            if t < best:
                best, cell = t, (int(r), int(c))
    return best, cell


def ray_cells(grid, px, py, dx, dy, until):
    """Cells whose open interior the ray enters at a parameter below ``until``."""
    rows, cols = grid.shape
    out = set()
    for r in range(rows):
        for c in range(cols):
            iv = open_square_interval(px, py, dx, dy, r, c)
            if iv and iv[1] > 0 and max(iv[0], 0.0) < until:
                out.add((r, c))
    return out


def visible_cells(grid, px, py, yaw, range_cells, fov):
    """Free cells whose centre is within range and the FOV, with an unblocked segment.

    Only cells in the range's bounding box can qualify, and only occupied cells that
    meet the segment's bounding box can block it: the loops skip the rest."""
    rows, cols = grid.shape
    hx, hy = math.cos(yaw), math.sin(yaw)
    out = set()
    r0, r1 = max(math.floor(py - range_cells), 0), min(math.floor(py + range_cells), rows - 1)
    c0, c1 = max(math.floor(px - range_cells), 0), min(math.floor(px + range_cells), cols - 1)
    for r in range(r0, r1 + 1):
        for c in range(c0, c1 + 1):
            if grid[r, c]:
                continue
            dx, dy = c + 0.5 - px, r + 0.5 - py
            d = math.hypot(dx, dy)
            if d > range_cells or dx * hx + dy * hy < math.cos(fov / 2) * d:
                continue
            blocked = False
            for orow in range(max(math.floor(min(py, r + 0.5)), 0), min(math.floor(max(py, r + 0.5)), rows - 1) + 1):
                for ocol in range(max(math.floor(min(px, c + 0.5)), 0), min(math.floor(max(px, c + 0.5)), cols - 1) + 1):
                    if grid[orow, ocol]:
                        iv = open_square_interval(px, py, dx, dy, orow, ocol)
                        if iv and iv[1] > 0 and iv[0] < 1:
                            blocked = True
            if not blocked:
                out.add((r, c))
    return out


def disc_hits(grid, px, py, radius):
    """Disc overlaps an occupied square or leaves the grid (cell units)."""
    rows, cols = grid.shape
    if px - radius < 0 or py - radius < 0 or px + radius > cols or py + radius > rows:
        return True
    for r, c in zip(*np.nonzero(grid)):
        nx = max(c - px, 0, px - (c + 1))
        ny = max(r - py, 0, py - (r + 1))
        if nx * nx + ny * ny < radius * radius:
            return True
    return False
