"""Sensor kernels for one env: LiDAR scan (with mapping) and camera coverage."""

import math

import numpy as np
from numba import njit

from toolkit.sim.bits import box_mask, get_bit, set_bit, widen_box
from toolkit.sim.geometry import cast_ray, wall


@njit(cache=True)
def lidar_scan(walls, woff, rows, cols, tcols, gx, gy, yaw, beam_dirs, range_cells, known, occ, out, out_row, res,
               lidar_range, box):
    """Cast every beam (float64 (beams, 2): cos and sin of its angle from ``yaw``) from
    (gx, gy) through the ground truth (tile plane ``walls`` from word ``woff``), write
    distances / ``lidar_range`` (in [0, 1]) into ``out[out_row]`` (float32 (N, beams)),
    mark the robot map (uint64 tile planes ``known``, ``occ``) and widen ``box`` (int64
    (4,), see ``bits``) over the cells marked."""
    # each beam's direction is the heading's rotated by the beam's angle: two trig calls
    # per scan instead of two per beam
    cy = math.cos(yaw)
    sy = math.sin(yaw)
    for b in range(beam_dirs.shape[0]):
        dx = cy * beam_dirs[b, 0] - sy * beam_dirs[b, 1]
        dy = sy * beam_dirs[b, 0] + cy * beam_dirs[b, 1]
        d = cast_ray(walls, woff, rows, cols, tcols, gx, gy, dx, dy, range_cells, known, occ)
        out[out_row, b] = d * res / lidar_range
        # The ray's cells lie between its ends; 2 cells of margin for rounding.
        ex = gx + d * dx
        ey = gy + d * dy
        widen_box(box, int(math.floor(min(gy, ey))) - 2, int(math.floor(max(gy, ey))) + 2,
                  int(math.floor(min(gx, ex))) - 2, int(math.floor(max(gx, ex))) + 2)


# The camera sweeps four quadrants around the robot: quadrant q's axis points at angle
# q * pi / 2 (E, N, W, S); u is the distance along it and v across it, and the quadrant
# holds the directions of slope v / u in [-1, 1]. Every cell centre but one exactly
# under the robot lies in one (those on a diagonal in two, which agree; the searched
# bit counts them once).
_PAD = 1e-6  # rad: the FOV slope window is a superset; each cell gets the exact test
_EPS = 1e-9  # cells: margin for rounding when turning a slope interval into cells


@njit(cache=True, inline="always")
def _lowest_slope(va, ua, ub):
    """Lowest slope v / u of the rays from the origin through the open box (ua, ub) x
    (va, ...), 0 <= ua < ub: through its corner (ub, va) or (ua, va)."""
    if va >= 0.0:
        return va / ub
    if ua > 0.0:
        return va / ua
    return -math.inf


@njit(cache=True, inline="always")
def _highest_slope(vb, ua, ub):
    """Highest slope of the rays through the open box (ua, ub) x (..., vb)."""
    if vb <= 0.0:
        return vb / ub
    if ua > 0.0:
        return vb / ua
    return math.inf


@njit(cache=True, inline="always")
def _slope_at_least(v, u, a):
    """``v / u >= a`` (u > 0) as the rounded division decides it; divides only when
    v - a u is too close to 0 for its sign to be sure (it rounds at about 1e-16 of
    |v| + u, the margin is 1e-12)."""
    d = v - a * u
    if abs(d) > 1e-12 * (abs(v) + u):
        return d > 0.0
    return v / u >= a


@njit(cache=True, inline="always")
def _slope_at_most(v, u, b):
    """``v / u <= b`` (u > 0), like ``_slope_at_least``."""
    d = v - b * u
    if abs(d) > 1e-12 * (abs(v) + u):
        return d < 0.0
    return v / u <= b


@njit(cache=True, inline="always")
def _centre_range(a, b, ut, pn, n0, n1):
    """(first, last) n in n0..n1 whose cell centre, at u = ``ut`` and v = n + 0.5 - pn,
    has a slope in [a, b] (first > last: none). Slopes grow with n; the guess from a
    and b is corrected by exact tests at both ends."""
    if ut <= 0.0:
        return n1 + 1, n1
    na = min(max(int(math.ceil(a * ut + pn - 0.5)), n0), n1 + 1)
    while na > n0 and _slope_at_least((na - 1) + 0.5 - pn, ut, a):
        na -= 1
    while na <= n1 and not _slope_at_least(na + 0.5 - pn, ut, a):
        na += 1
    nb = min(max(int(math.floor(b * ut + pn - 0.5)), n0 - 1), n1)
    while nb < n1 and _slope_at_most((nb + 1) + 0.5 - pn, ut, b):
        nb += 1
    while nb >= n0 and not _slope_at_most(nb + 0.5 - pn, ut, b):
        nb -= 1
    return na, nb


@njit(cache=True, inline="always")
def _fov_window(q, heading, half):
    """Slope intervals [lo0, hi0], [lo1, hi1] of quadrant ``q`` that the field of view
    (``heading`` in [-pi, pi], half angle ``half`` < pi, padded) reaches: (count, lo0,
    hi0, lo1, hi1), disjoint; the two only when the view wraps round behind the robot."""
    quarter = math.pi / 4
    # A slope s of quadrant q is the direction q * pi / 2 + flip * atan(s).
    flip = q == 1 or q == 2
    delta = heading - q * (math.pi / 2)
    if delta <= -math.pi:
        delta += 2.0 * math.pi
    n = 0
    lo0 = hi0 = lo1 = hi1 = 0.0
    for k in (-1, 0, 1):
        a = max(delta + 2.0 * math.pi * k - half - _PAD, -quarter)
        b = min(delta + 2.0 * math.pi * k + half + _PAD, quarter)
        if a > b:
            continue
        if flip:
            a, b = -b, -a
        # tan(pi / 4) rounds below 1: the diagonals themselves must stay inside
        lo = -1.0 if a <= -quarter else math.tan(a)
        hi = 1.0 if b >= quarter else math.tan(b)
        if n == 0:
            lo0, hi0 = lo, hi
        else:
            lo1, hi1 = lo, hi
        n += 1
    return n, lo0, hi0, lo1, hi1


CAMERA_SLOPES = 16
"""Slope intervals a camera scratch array holds (``camera_sweep``): more than a column
of a cluttered world leaves open at 0.5 m cells."""


@njit(cache=True)
def _grown(iv, cap):
    """``iv`` (float64 (2, 2, k)) copied into a (2, 2, ``cap``) array, cap >= k."""
    out = np.empty((2, 2, cap))
    out[:, :, : iv.shape[2]] = iv
    return out


@njit(cache=True, inline="always")
def _nothing_to_do(walls, woff, searched, tcols, along_y, m, n, e, lo, hi):
    """Cells n..e (one tile's, inside the grid) of column ``m`` hold no wall, and those of
    lo..hi are all searched already."""
    if along_y:  # the column is grid row m
        word = (m >> 3) * tcols + (n >> 3)
        cells = box_mask(m & 7, m & 7, n & 7, e & 7)
    else:  # grid column m
        word = (n >> 3) * tcols + (m >> 3)
        cells = box_mask(n & 7, e & 7, m & 7, m & 7)
    if walls[woff + word] & cells:
        return False
    if lo > hi:
        return True
    todo = box_mask(m & 7, m & 7, lo & 7, hi & 7) if along_y else box_mask(lo & 7, hi & 7, m & 7, m & 7)
    return (todo & ~searched[word]) == 0


@njit(cache=True)
def camera_sweep(walls, woff, rows, cols, tcols, gx, gy, yaw, range_cells, cos_half_fov, searched, scratch):
    """Mark as searched every ground-truth-free cell whose centre is within
    ``range_cells`` of (gx, gy) (d² <= range²), inside the field of view (angle to the
    heading ``yaw`` at most half the FOV, i.e. cos >= ``cos_half_fov``) and in line of
    sight: the segment from (gx, gy) to the centre crosses no occupied cell's (nor any
    cell outside the grid's) open interior, so a ray through a corner between two cells
    passes. Returns how many cells were newly searched.

    ``walls`` is the ground truth as a tile plane (world at word ``woff``, ``rows`` x
    ``cols``), ``searched`` the env's tile plane (``tcols`` tiles per row); positions in
    cells. ``scratch`` (float64 (2, 2, k), k >= 2) holds the slope intervals: an
    allocation per call cost more than the sweep of a few columns (a larger set is
    allocated when ``k`` does not suffice).

    Shadowcasting, so the cost follows the cells in view: each quadrant is swept column
    by column outward from the robot, keeping the closed intervals of slopes v / u that
    no occupied cell of an earlier column blocks (each blocks the open interval of
    slopes through its interior). A centre in a column is seen when its slope lies in
    one of them: the segment to it crosses only earlier columns and its own cell.
    """
    hx = math.cos(yaw)
    hy = math.sin(yaw)
    half = math.acos(min(max(cos_half_fov, -1.0), 1.0))
    r2 = range_cells * range_cells
    new = 0
    # the robot exactly on a cell centre: that cell is in no quadrant, and in view
    r = int(math.floor(gy))
    c = int(math.floor(gx))
    if c + 0.5 - gx == 0.0 and r + 0.5 - gy == 0.0 and not wall(walls, woff, rows, cols, tcols, r, c):
        if set_bit(searched, r, c, tcols):
            new += 1
    # Slope intervals of the column being swept (iv[cur]) and of the next (iv[1 - cur]):
    # iv[k, 0, i] lo and iv[k, 1, i] hi of interval i. Each is swept on its own, so
    # their order does not matter.
    iv = scratch
    cap = iv.shape[2]
    heading = math.atan2(hy, hx)
    for q in range(4):
        along_y = q == 1 or q == 3  # u runs along rows (N, S) or columns (E, W)
        sign = 1 if q < 2 else -1  # u grows with the major index (E, N) or falls (W, S)
        pm = gy if along_y else gx
        pn = gx if along_y else gy
        n_major = rows if along_y else cols
        n_minor = cols if along_y else rows
        cur = 0
        if half + _PAD >= math.pi:
            count = 1
            iv[cur, 0, 0] = -1.0
            iv[cur, 1, 0] = 1.0
        else:
            count, iv[cur, 0, 0], iv[cur, 1, 0], iv[cur, 0, 1], iv[cur, 1, 1] = _fov_window(q, heading, half)
        m = int(math.floor(pm)) if sign > 0 else int(math.ceil(pm)) - 1  # first column with u > 0 in it
        while count > 0 and 0 <= m < n_major:
            # Column m spans u in (ua, ub); the same float expression gives an edge
            # shared by two columns (or rows), so a corner has one slope.
            if sign > 0:
                ua = m - pm
                ub = (m + 1) - pm
            else:
                ua = pm - (m + 1)
                ub = pm - m
            if ua + 0.5 > range_cells:
                break  # no centre in range here or beyond
            uc = max(ua, 0.0)
            # Cells past the range disc neither hold targets nor block a segment to one.
            lim = math.sqrt(max(r2 - uc * uc, 0.0))
            nn = 0
            nxt = 1 - cur
            ut = sign * ((m + 0.5) - pm)  # u of the column's centres, as dx or dy below
            for i in range(count):
                a = iv[cur, 0, i]
                b = iv[cur, 1, i]
                n0 = int(math.floor(pn + max(min(a * uc, a * ub), -lim) - _EPS))
                n1 = int(math.floor(pn + min(max(b * uc, b * ub), lim) + _EPS))
                if nn + n1 - n0 + 2 > cap:
                    cap = 2 * (nn + n1 - n0 + 2)
                    iv = _grown(iv, cap)
                na, nb = _centre_range(a, b, ut, pn, n0, n1)
                start = a  # lowest slope of [a, b] not yet blocked in this column
                # The open slope intervals of occupied cells n, n + 1 overlap, so a run of
                # them blocks (lowest of its first, highest of its last). (Between two
                # whose shared edge lies at v = 0 slope 0 stays open, but then pn is a
                # whole number and no centre has v = 0.)
                run = False
                n = n0
                while n <= n1:
                    # Cells n.. to the end of their tile that hold no wall and no centre
                    # left to test change nothing: skip them in one step (after the first
                    # views most of the cone is searched already).
                    if not run and 0 <= n and (n | 7) < n_minor:
                        e = min(n1, n | 7)
                        if _nothing_to_do(walls, woff, searched, tcols, along_y, m, n, e, max(n, na), min(e, nb)):
                            n = e + 1
                            continue
                    r = m if along_y else n
                    c = n if along_y else m
                    if wall(walls, woff, rows, cols, tcols, r, c):
                        if not run:
                            run = True
                            blo = _lowest_slope(n - pn, uc, ub)
                            if blo >= start:
                                iv[nxt, 0, nn] = start
                                iv[nxt, 1, nn] = min(blo, b)
                                nn += 1
                    else:
                        if run:
                            run = False
                            start = max(start, _highest_slope(n - pn, uc, ub))
                            if start > b:
                                break
                        if na <= n <= nb and not get_bit(searched, r, c, tcols):
                            dx = c + 0.5 - gx
                            dy = r + 0.5 - gy
                            d2 = dx * dx + dy * dy
                            if not (d2 > r2 or dx * hx + dy * hy < cos_half_fov * math.sqrt(d2)):
                                set_bit(searched, r, c, tcols)
                                new += 1
                    n += 1
                if run:
                    start = max(start, _highest_slope((n1 + 1) - pn, uc, ub))
                if start <= b:
                    iv[nxt, 0, nn] = start
                    iv[nxt, 1, nn] = b
                    nn += 1
            cur = nxt
            count = nn
            m += sign
    return new
