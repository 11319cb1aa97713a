"""Unicycle motion in sub-steps with a collision test after each."""

import math

from numba import njit

from toolkit.sim.geometry import disc_collides


@njit(cache=True)
def move(pose, i, v, w, dt, max_sub, grids, off, rows, cols, res, ox, oy, radius):
    """Drive env ``i``'s pose (x, y, yaw) at (v, w) for ``dt`` in equal sub-steps no
    longer than ``max_sub`` metres, integrating the unicycle exactly on each.

    Returns (collided, metres travelled). On a collision the pose (heading included)
    stays at the last collision-free sub-step.
    """
    n = max(1, int(math.ceil(abs(v) * dt / max_sub)))
    h = dt / n
    x = pose[i, 0]
    y = pose[i, 1]
    th = pose[i, 2]
    travelled = 0.0
    rc = radius / res
    hit = False
    for _ in range(n):
        if abs(w) > 1e-12:
            th1 = th + w * h
            nx = x + v / w * (math.sin(th1) - math.sin(th))
            ny = y - v / w * (math.cos(th1) - math.cos(th))
        else:
            th1 = th
            nx = x + v * h * math.cos(th)
            ny = y + v * h * math.sin(th)
        hit = disc_collides(grids, off, rows, cols, (nx - ox) / res, (ny - oy) / res, rc)
        if hit:
            break
        x, y, th = nx, ny, th1
        travelled += abs(v) * h
    pose[i, 0] = x
    pose[i, 1] = y
    pose[i, 2] = math.atan2(math.sin(th), math.cos(th))  # keep the heading in (-pi, pi]
    return hit, travelled
