"""Unicycle motion in sub-steps with a collision test after each."""

import math

from numba import njit

from toolkit.sim.geometry import disc_collides


@njit(cache=True)
def move(pose, i, v, w, dt, max_sub, walls, woff, rows, cols, res, ox, oy, radius):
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
    # sin and cos of the heading carry over from one sub-step's end to the next's start
    s0 = math.sin(th)
    c0 = math.cos(th)
    for _ in range(n):
        if abs(w) > 1e-12:
            th1 = th + w * h
            s1 = math.sin(th1)
            c1 = math.cos(th1)
            nx = x + v / w * (s1 - s0)
            ny = y - v / w * (c1 - c0)
        else:
            th1 = th
            s1 = s0
            c1 = c0
            nx = x + v * h * c0
            ny = y + v * h * s0
        hit = disc_collides(walls, woff, rows, cols, (nx - ox) / res, (ny - oy) / res, rc)
        if hit:
            break
        x, y, th = nx, ny, th1
        s0, c0 = s1, c1
        travelled += abs(v) * h
    pose[i, 0] = x
    pose[i, 1] = y
    pose[i, 2] = math.atan2(math.sin(th), math.cos(th))  # keep the heading in (-pi, pi]
    return hit, travelled
