"""Path following within the simulator's speed limits.

The target is the first path point at least ``lookahead`` metres from the robot (past
the closest one). With a heading error above ``turn_threshold`` the robot turns in
place; otherwise it drives at up to v_max * cos(error) while turning, never further in
one step than the path's end. Angular speed e / dt (clipped) would null the error in
one step.
"""

import math

from numba import njit


@njit(cache=True)
def follow(px, py, yaw, path, plen, pos, cols, res, ox, oy, lookahead, turn_threshold, v_max, w_max, dt):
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
    target = plen - 1
    for j in range(pos, plen):
        r = path[j] // cols
        c = path[j] - r * cols
        if math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py) >= lookahead:
            target = j
            break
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
