"""Path following within the simulator's speed limits.

The target is the farthest path point within ``lookahead`` metres (past the closest
one) whose straight segment from the robot crosses only traversable cells, so shortcuts
never cut a wall corner; at least the next path point. With a heading error above
``turn_threshold`` the robot turns in place; otherwise it drives at up to
v_max * cos(error) while turning, never further in one step than the path's end.
Angular speed e / dt (clipped) would null the error in one step.
"""

import math

from numba import njit

from toolkit.frontier.grid import traversable


@njit(cache=True)
def segment_clear(mode, grids, off, rows, cols, known, occ, foot_dr, foot_dc, gx0, gy0, gx1, gy1):
    """True when every point of the segment (cell units), sampled each quarter cell,
    lies in a traversable cell, except within half a cell of its start (the robot may
    stand in a cell next to a wall)."""
    length = math.hypot(gx1 - gx0, gy1 - gy0)
    n = int(math.ceil(length / 0.25))
    for s in range(1, n + 1):
        f = s / n
        if f * length < 0.5:
            continue
        r = int(math.floor(gy0 + f * (gy1 - gy0)))
        c = int(math.floor(gx0 + f * (gx1 - gx0)))
        if not traversable(mode, grids, off, rows, cols, known, occ, r, c, foot_dr, foot_dc):
            return False
    return True


@njit(cache=True)
def follow(px, py, yaw, path, plen, pos, cols, res, ox, oy, lookahead, turn_threshold, v_max, w_max, dt,
           mode, grids, off, rows, known, occ, foot_dr, foot_dc):
    """(v, w, new position on the path) for a robot at (px, py, yaw) following the
    flat cell indices ``path[:plen]``, currently near index ``pos``."""
    best = pos
    best_d = math.inf
    for j in range(pos, min(pos + 8, plen)):
        r = path[j] // cols
        c = path[j] - r * cols
        d = math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py)
        if d < best_d:
            best_d = d
            best = j
    pos = best
    target = min(pos + 1, plen - 1)
    gx = (px - ox) / res
    gy = (py - oy) / res
    for j in range(pos + 1, plen):
        r = path[j] // cols
        c = path[j] - r * cols
        if math.hypot(c + 0.5 - gx, r + 0.5 - gy) * res > lookahead:
            break
        if segment_clear(mode, grids, off, rows, cols, known, occ, foot_dr, foot_dc, gx, gy, c + 0.5, r + 0.5):
            target = j
    r = path[target] // cols
    c = path[target] - r * cols
    tx = ox + (c + 0.5) * res
    ty = oy + (r + 0.5) * res
    err = math.atan2(ty - py, tx - px) - yaw
    err = math.atan2(math.sin(err), math.cos(err))
    w = min(max(err / dt, -w_max), w_max)
    if abs(err) > turn_threshold:
        return 0.0, w, pos
    r = path[plen - 1] // cols
    c = path[plen - 1] - r * cols
    remaining = math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py)
    v = min(v_max * math.cos(err), remaining / dt)
    return max(v, 0.0), w, pos
