"""Path following within the simulator's speed limits, safe at every grid resolution.

The target is the farthest path point within ``lookahead`` metres (up to the first one
beyond it) whose straight segment from the robot is safe: every sample, a quarter cell
apart, lies in a free cell (known free; the ground truth's for the oracles) with the
robot disc plus a margin clear of every known obstacle (``costmap.point_clear``); at least
the next path point. Where no segment keeps the margin (a doorway the robot only just
fits), the disc alone is kept, the target moved to the clearest point across the way
(the doorway's middle, which cell centres may all miss) and the speed capped. With a
heading error above ``turn_threshold`` the robot turns in
place; otherwise it drives at up to v_max * cos(error) while turning, never further in
one step than the target or the path's end. Angular speed e / dt (clipped) would null
the error in one step.

Before it is returned, the step is checked: the simulator's own sub-steps of the arc
(``toolkit.sim.motion.move``) must keep the disc clear of every obstacle the planner
knows and of the unknown cells beside them (likely more of the same obstacle: a
36-beam LiDAR leaves gaps in surfaces at fine resolutions); the speed is halved until
they do (turning in place moves no part of the disc). On the robot's map the disc also
keeps off every cell that neither sensor has seen: a small obstacle can lie between two
beams of a sparse scan (a 6 cm speck on nav2_warehouse at 0.03 m). A robot so blocked
while facing its way turns in place, so that the LiDAR maps what it has not seen.
"""

import math

from numba import njit

from toolkit.frontier.blocks import known_free
from toolkit.frontier.costmap import point_clear


@njit(cache=True)
def segment_safe(m, px, py, tx, ty, need):
    """True when every sample of the segment (world points (px, py) -> (tx, ty), a
    quarter cell apart, the start excluded) lies in a free cell of map ``m`` (a
    ``MapView``) and keeps ``need`` metres from every obstacle square."""
    rows = m.rows
    cols = m.cols
    res = m.res
    ox = m.ox
    oy = m.oy
    length = math.hypot(tx - px, ty - py)
    n = int(math.ceil(length / (0.25 * res)))
    tcols = (cols + 7) >> 3
    for s in range(1, n + 1):
        f = s / n
        x = px + f * (tx - px)
        y = py + f * (ty - py)
        r = int(math.floor((y - oy) / res))
        c = int(math.floor((x - ox) / res))
        if r < 0 or c < 0 or r >= rows or c >= cols:
            return False
        if m.mode_gt:
            if m.grids[m.off + r * cols + c] != 0:
                return False
        elif not known_free(m.known, m.occ, m.searched, r, c, tcols):
            return False
        if not point_clear(m, x, y, need, False):
            return False
    return True


@njit(cache=True)
def clearance_at(m, px, py, limit, seen=False):
    """Metres from (px, py) to the nearest obstacle square of ``m`` (to the nearest
    unseen cell where ``seen``), or ``limit`` if farther (bisection to a millimetre)."""
    if point_clear(m, px, py, limit, True, seen):
        return limit
    lo = 0.0
    hi = limit
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        if point_clear(m, px, py, mid, True, seen):
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def step_safe(m, px, py, yaw, v, w, dt, max_sub, need, seen=False):
    """True when every sub-step pose of the simulator's unicycle arc at (v, w) for
    ``dt`` (sub-steps of at most ``max_sub`` metres, as ``toolkit.sim.motion.move``)
    keeps ``need`` metres from every obstacle square of ``m`` (from every unseen cell
    where ``seen``)."""
    n = max(1, int(math.ceil(abs(v) * dt / max_sub)))
    h = dt / n
    x = px
    y = py
    th = yaw
    for _ in range(n):
        if abs(w) > 1e-12:
            th1 = th + w * h
            nx = x + v / w * (math.sin(th1) - math.sin(th))
            ny = y - v / w * (math.cos(th1) - math.cos(th))
        else:
            th1 = th
            nx = x + v * h * math.cos(th)
            ny = y + v * h * math.sin(th)
        if not point_clear(m, nx, ny, need, True, seen):
            return False
        x, y, th = nx, ny, th1
    return True


@njit(cache=True)
def safe_speed(m, p, px, py, yaw, v, w, seen=False):
    """The speed, ``v`` halved up to five times or 0, at which the step (v, w) from
    (px, py, yaw) keeps ``p.radius`` plus a millimetre from the obstacles of map ``m``
    and the unknown cells beside them (``step_safe``), or the clearance the robot
    already has if less, so that it can always back out. Where ``seen``, from every
    cell neither sensor has seen instead, or as far as it already is if less."""
    need = p.radius + 1e-3
    tries = 0
    while not step_safe(m, px, py, yaw, v, w, p.dt, p.substep * m.res, need, seen):
        if tries == 0:  # the robot may already be nearer than that: then keep what it has
            keep = clearance_at(m, px, py, need, seen)
            need = keep if seen else max(min(need, keep), p.radius)
        tries += 1
        v = 0.5 * v if tries < 6 else 0.0
        if v == 0.0:
            break
    return v


#: Fraction of v_max at most through a stretch narrower than the margin: the LiDAR
#: maps the jambs from more poses, and each checked step is short.
NARROW_SPEED = 0.5


@njit(cache=True)
def farthest_safe(m, px, py, path, pos, last, fallback, need, narrow_need):
    """(index, narrow) of the farthest path point in (pos, last] whose segment from
    the robot keeps ``need`` metres from obstacles (``fallback`` if none); where none
    does, a doorway the robot only just fits: the farthest that keeps ``narrow_need``,
    with ``narrow`` True."""
    cols = m.cols
    res = m.res
    for clearance in (need, narrow_need):
        for j in range(last, pos, -1):
            r = path[j] // cols
            c = path[j] - r * cols
            if segment_safe(m, px, py, m.ox + (c + 0.5) * res, m.oy + (r + 0.5) * res, clearance):
                return j, clearance != need
    return fallback, True


@njit(cache=True)
def centred(m, px, py, tx, ty, limit):
    """The point within a cell of (tx, ty), across the way from the robot at (px, py),
    that is clearest of the obstacles of ``m`` (up to ``limit`` m): the middle of a
    doorway whose cell centres all lie off it."""
    dx = tx - px
    dy = ty - py
    n = math.hypot(dx, dy)
    if n < 1e-9:
        return tx, ty
    nx = -dy / n
    ny = dx / n
    best = clearance_at(m, tx, ty, limit)
    bx = tx
    by = ty
    for s in range(-4, 5):
        if s == 0:
            continue
        x = tx + 0.25 * s * m.res * nx
        y = ty + 0.25 * s * m.res * ny
        cl = clearance_at(m, x, y, limit)
        if cl > best + 1e-4:
            best = cl
            bx = x
            by = y
    return bx, by


@njit(cache=True)
def follow(m, p, px, py, yaw, path, plen, pos):
    """(v, w, new position on the path) for a robot at (px, py, yaw) on map ``m`` (a
    ``MapView``) following the flat cell indices ``path[:plen]``, currently near index
    ``pos``, within the limits of ``p`` (the ``Params``). Segments keep ``p.radius +
    p.margin`` metres clear of known obstacles; where none does (a doorway the robot
    only just fits), ``p.radius`` and a millimetre, driven at ``NARROW_SPEED`` towards the
    doorway's middle (``centred``). The step keeps ``p.radius`` plus a millimetre from
    known obstacles and the unknown cells beside them, and on the robot's map from every
    cell no sensor has seen (or the clearance the robot already has, if less, so it can
    always back out); blocked so, it turns in place to map what it has not seen."""
    cols = m.cols
    res = m.res
    ox = m.ox
    oy = m.oy
    v_max = p.v_max
    dt = p.dt
    radius = p.radius
    best = pos
    best_d = math.inf
    window = 8 + int(2.0 * v_max * dt / res)  # the robot may pass several cells per step
    for j in range(pos, min(pos + window, plen)):
        r = path[j] // cols
        c = path[j] - r * cols
        d = math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py)
        if d < best_d:
            best_d = d
            best = j
    pos = best
    target = min(pos + 1, plen - 1)
    last = pos
    while last + 1 < plen:
        r = path[last + 1] // cols
        c = path[last + 1] - r * cols
        if math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py) > p.lookahead:
            break
        last += 1
    target, narrow = farthest_safe(m, px, py, path, pos, last, target, radius + p.margin, radius + 1e-3)
    r = path[target] // cols
    c = path[target] - r * cols
    tx = ox + (c + 0.5) * res
    ty = oy + (r + 0.5) * res
    if narrow:
        tx, ty = centred(m, px, py, tx, ty, radius + p.margin)
    err = math.atan2(ty - py, tx - px) - yaw
    err = math.atan2(math.sin(err), math.cos(err))
    w = min(max(err / dt, -p.w_max), p.w_max)
    if abs(err) > p.turn:
        return 0.0, w, pos
    r = path[plen - 1] // cols
    c = path[plen - 1] - r * cols
    remaining = math.hypot(ox + (c + 0.5) * res - px, oy + (r + 0.5) * res - py)
    v = max(min(v_max * math.cos(err), remaining / dt, math.hypot(tx - px, ty - py) / dt), 0.0)
    if narrow:
        v = min(v, NARROW_SPEED * v_max)
    if v > 0.0:
        v = safe_speed(m, p, px, py, yaw, v, w)
        if v > 0.0 and not m.mode_gt:  # an oracle knows what no sensor has seen
            v = safe_speed(m, p, px, py, yaw, v, w, True)
        if v == 0.0 and abs(w) < 0.25 * p.w_max:
            # Blocked facing the way on: turn in place, so that the LiDAR maps what it
            # has not seen (the unknown cells beside a jamb count as obstacle till then).
            w = p.w_max
    return v, w, pos
