"""Batched step, reset and observation kernels: one ``prange`` iteration per env.

Every env reads only its own rows of the state and the shared read-only world arrays,
and draws from its own random stream, so results do not depend on the thread count.
The parallel loops run over a list of env indices (``ids``: the active envs, or those
to reset): a test of ``active`` inside the loop stopped LLVM from vectorising the crop
loop, which then cost twice as much.

A step is one visit per env, done whole while the env's planes are in the cache: move,
sense, find artifacts, restart if it finished (unless a reset hook must choose first,
then ``reset_envs`` follows for those alone) and observe. One parallel loop per step
also means one wait for the other threads: on a shared machine each wait can last as
long as the scheduler keeps one of them off its core.

The argument groups (``toolkit.sim.state``) are unpacked into local names, one
statement each, before every ``prange`` loop: numba 0.68 silently drops writes made
inside a parallel loop through a named tuple's field (``env.t[i] += 1``) or through
names bound by one tuple assignment (``t, s = env.t, env.s``); ``t = env.t`` works.
Functions that write through the groups' fields (``_restart``, the artifact
detector) are called, not inlined, from those loops.
"""

import math

import numpy as np
from numba import get_thread_id, njit, prange

from toolkit.sim.bits import box_counts, clear_box, empty_box, prefetch_box, unsigned, widen_box
from toolkit.sim.artifacts import begin_sightings, detect_env
from toolkit.sim.constants import EPISODE_FIELDS, MAX_POOL, POOLED_LEVELS
from toolkit.sim.motion import move
from toolkit.sim.rng import uniform
from toolkit.sim.sensors import camera_sweep, lidar_scan

# Indices of the float64 ``params`` vector (scalars of SimConfig the kernels need).
(P_DT, P_RADIUS, P_SUBSTEP, P_LIDAR_RANGE, P_CAM_RANGE, P_COS_HALF_FOV, P_PENALTY, P_MAX_STEPS, P_RANDOM_START,
 P_V_MAX, P_W_MAX) = range(11)
N_PARAMS = 11
_EP_ARTIFACTS = EPISODE_FIELDS.index("artifacts_found")  # the last column of a step's statistics


@njit(cache=True, inline="always")
def _sense(i, w, pose, ws, params, beam_dirs, planes, lidar, slopes):
    """Camera then LiDAR at env i's pose on world w (``slopes[i]``: the camera's scratch);
    widens ``planes.touched[i]`` over the cells they may mark; returns newly searched
    cells."""
    rs = ws.res[w]
    gx = (pose[i, 0] - ws.origin[w, 0]) / rs
    gy = (pose[i, 1] - ws.origin[w, 1]) / rs
    rows = ws.rows[w]
    cols = ws.cols[w]
    woff = ws.walls_offset[w]
    tcols = (cols + 7) >> 3
    cam = params[P_CAM_RANGE] / rs
    box = planes.touched[i]
    new = camera_sweep(ws.walls, woff, rows, cols, tcols, gx, gy, pose[i, 2], cam,
                       params[P_COS_HALF_FOV], planes.searched[i], slopes[i])
    widen_box(box, int(math.floor(gy - cam)) - 1, int(math.floor(gy + cam)) + 1,
              int(math.floor(gx - cam)) - 1, int(math.floor(gx + cam)) + 1)
    lidar_scan(ws.walls, woff, rows, cols, tcols, gx, gy, pose[i, 2], beam_dirs,
               params[P_LIDAR_RANGE] / rs, planes.known[i], planes.occupied[i], lidar, i, rs, params[P_LIDAR_RANGE],
               box)
    return new


@njit(cache=True)
def _restart(i, next_world, next_start, env, ws, starts, params, beam_dirs, planes, lidar, last_action, slopes):
    """Start env i's next episode: world ``next_world[i]``, pose ``next_start[i]`` unless
    it is NaN, else the world's start (or a random reachable cell and heading drawn from
    the env's stream when random starts are on); clear its layers (the tiles of
    ``planes.touched[i]`` on its last world) and sense once. (A function of its own, not
    inlined into the parallel loops that call it: its writes go through the groups'
    fields.)"""
    last = env.world[i]
    rows = ws.rows
    cols = ws.cols
    for plane in (planes.known, planes.occupied, planes.searched):
        clear_box(plane[i], planes.touched[i], rows[last], cols[last])
    empty_box(planes.touched[i])
    w = next_world[i]
    env.world[i] = w
    pose = env.pose
    if not math.isnan(next_start[i, 0]):
        pose[i, 0] = next_start[i, 0]
        pose[i, 1] = next_start[i, 1]
        pose[i, 2] = next_start[i, 2]
    elif params[P_RANDOM_START] != 0.0:
        off = starts.offset
        n = off[w + 1] - off[w]
        k = starts.cells[off[w] + min(int(uniform(env.rng, i) * n), n - 1)]
        pose[i, 0] = ws.origin[w, 0] + (k % cols[w] + 0.5) * ws.res[w]
        pose[i, 1] = ws.origin[w, 1] + (k // cols[w] + 0.5) * ws.res[w]
        pose[i, 2] = uniform(env.rng, i) * 2.0 * math.pi - math.pi
    else:
        pose[i, 0] = starts.pose[w, 0]
        pose[i, 1] = starts.pose[w, 1]
        pose[i, 2] = starts.pose[w, 2]
    env.t[i] = 0
    env.t_start[i] = 0
    env.path_m[i] = 0.0
    last_action[i, 0] = 0.0
    last_action[i, 1] = 0.0
    env.searched_cells[i] = _sense(i, w, pose, ws, params, beam_dirs, planes, lidar, slopes)


@njit(parallel=True, cache=True)
def reset_envs(ids, next_world, next_start, env, ws, starts, params, beam_dirs, planes, lidar, last_action,
               slopes, crops, observe_them, arts, seen, detect):
    """Start a new episode in every env of ``ids`` (``_restart``); with ``detect``, note
    the artifacts its first view shows (``seen``, see ``artifacts``: found, not new);
    with ``observe_them``, write its crops (``crops``, see ``observe``)."""
    size, crop_res, scales, pooled, map_value, max_steps = _crop_settings(crops)
    map_crop = crops.map
    searched_crop = crops.searched
    time_frac = crops.time
    scratch = crops.cells
    for j in prange(ids.shape[0]):
        i = ids[j]
        _restart(i, next_world, next_start, env, ws, starts, params, beam_dirs, planes, lidar, last_action, slopes)
        if detect:
            begin_sightings(i, env, ws, params[P_CAM_RANGE], planes.searched, arts, seen)
        if observe_them:
            _crop_env(i, env, ws, planes, size, crop_res, scales, pooled, map_value, max_steps, map_crop,
                      searched_crop, time_frac, scratch[get_thread_id()])


@njit(cache=True, inline="always")
def _prefetch_env(i, env, ws, planes, reach):
    """Start loading env i's plane words within ``reach`` cells of it: while one env is
    worked on, the next one's tiles come from memory (at 1024 envs and more, the other
    envs' steps have evicted them)."""
    w = env.world[i]
    rs = ws.res[w]
    gx = int((env.pose[i, 0] - ws.origin[w, 0]) / rs)
    gy = int((env.pose[i, 1] - ws.origin[w, 1]) / rs)
    nr = ws.rows[w]
    nc = ws.cols[w]
    prefetch_box(planes.known, i, gy - reach, gy + reach, gx - reach, gx + reach, nr, nc)
    prefetch_box(planes.occupied, i, gy - reach, gy + reach, gx - reach, gx + reach, nr, nc)
    prefetch_box(planes.searched, i, gy - reach, gy + reach, gx - reach, gx + reach, nr, nc)


# Cells around the next env whose plane words a step prefetches: most LiDAR rays and the
# camera's cells (10 cells at 0.5 m) lie within it.
_STEP_REACH = 16


@njit(cache=True, inline="always")
def _crop_reach(ws, crops):
    """Cells around an env whose plane words its crops read one by one and are worth
    loading ahead: half the finest crop's diagonal in cells of the finest-celled world;
    0 without crops or where its samples are sparser than tiles."""
    finest = ws.res.min()
    if crops.size == 0 or crops.resolution * crops.scales[0] > 8 * finest:
        return 0
    return int(crops.size * crops.resolution * crops.scales[0] / finest * 0.71) + 2


@njit(parallel=True, cache=True)
def step_envs(ids, actions, env, ws, reachable_m2, params, beam_dirs, planes, lidar, last_action, slopes, out, crops,
              observe_them, autoreset, restart, next_world, next_start, starts, arts, seen, detect):
    """Advance the envs ``ids`` (the active ones) one step with ``actions`` (N, 2) =
    clipped (v, w), and write them over the speed limits into ``last_action``; the
    others get reward 0 and no flags.

    Writes (``StepOut``) the reward (newly searched m² / dt, or the collision
    penalty), terminated (collision), truncated (step limit), done = either, and for
    done envs the finished episode's statistics (N, 9, ``EPISODE_FIELDS``).

    Each env's whole step is done in one visit, while its planes are in the cache,
    instead of a parallel pass over the batch per stage: with ``detect``, the artifacts
    its camera found (``seen``, see ``artifacts``); with ``restart`` (and
    ``autoreset``), a finished env starts its next episode at once (``_restart``, on
    ``next_world``, ``next_start``, ``starts``; the caller knows that no reset hook
    needs to choose first); with ``observe_them``, its crops (``crops``, see
    ``observe``), except where it finished and a reset still has to follow.
    """
    dt = params[P_DT]
    max_steps = int(params[P_MAX_STEPS])
    world = env.world
    pose = env.pose
    t = env.t
    t_start = env.t_start
    searched_cells = env.searched_cells
    path_m = env.path_m
    active = env.active
    reward = out.reward
    terminated = out.terminated
    truncated = out.truncated
    done = out.done
    ep = out.episode
    walls = ws.walls
    walls_offset = ws.walls_offset
    rows = ws.rows
    cols = ws.cols
    res = ws.res
    origin = ws.origin
    size, crop_res, scales, pooled, map_value, crop_max_steps = _crop_settings(crops)
    map_crop = crops.map
    searched_crop = crops.searched
    time_frac = crops.time
    scratch = crops.cells
    found = seen.found
    new_found = seen.new
    for i in range(actions.shape[0]):
        if not active[i]:
            reward[i] = 0.0
            terminated[i] = False
            truncated[i] = False
            done[i] = False
            if detect:
                new_found[i] = 0
    # the next env's words, for its sensors and for its crops (which at fine cells read
    # far more of them than the sensors write)
    reach = max(_STEP_REACH, _crop_reach(ws, crops) if observe_them else 0)
    for j in prange(ids.shape[0]):
        i = ids[j]
        if j + 1 < ids.shape[0]:
            _prefetch_env(ids[j + 1], env, ws, planes, reach)
        w = world[i]
        rs = res[w]
        hit, dist = move(pose, i, actions[i, 0], actions[i, 1], dt, params[P_SUBSTEP] * rs, walls, walls_offset[w],
                         rows[w], cols[w], rs, origin[w, 0], origin[w, 1], params[P_RADIUS])
        path_m[i] += dist
        t[i] += 1
        last_action[i, 0] = actions[i, 0] / params[P_V_MAX]
        last_action[i, 1] = actions[i, 1] / params[P_W_MAX]
        # Sense even after a collision: the final observation then matches the final
        # pose, and what the camera saw before the crash counts as searched.
        new = _sense(i, w, pose, ws, params, beam_dirs, planes, lidar, slopes)
        searched_cells[i] += new
        reward[i] = params[P_PENALTY] if hit else new * rs * rs / dt
        terminated[i] = hit
        truncated[i] = (not hit) and t[i] >= max_steps
        done[i] = terminated[i] or truncated[i]
        if done[i]:
            area = searched_cells[i] * rs * rs
            duration = (t[i] - t_start[i]) * dt
            ep[i, 0] = area
            ep[i, 1] = area / reachable_m2[w] if reachable_m2[w] > 0 else 0.0
            ep[i, 2] = duration
            ep[i, 3] = path_m[i]
            ep[i, 4] = 1.0 if hit else 0.0
            ep[i, 5] = area / duration
            ep[i, 6] = w
            ep[i, 7] = t_start[i]
        if detect:
            new_found[i] = detect_env(i, env, ws, params[P_CAM_RANGE], planes.searched, arts, seen)
            if done[i]:
                ep[i, _EP_ARTIFACTS] = found[i]
        waits = autoreset and done[i] and not restart  # the caller resets it, after the reset hook
        if autoreset and done[i] and restart:
            _restart(i, next_world, next_start, env, ws, starts, params, beam_dirs, planes, lidar, last_action, slopes)
            if detect:
                begin_sightings(i, env, ws, params[P_CAM_RANGE], planes.searched, arts, seen)
        if observe_them and not waits:
            _crop_env(i, env, ws, planes, size, crop_res, scales, pooled, map_value, crop_max_steps, map_crop,
                      searched_crop, time_frac, scratch[get_thread_id()])


@njit(cache=True, inline="always")
def pool_side(cells):
    """Side of the pooled block of a crop cell ``cells`` world cells wide: the largest
    power of two that fits, at most ``MAX_POOL`` (1: the cell is point-sampled)."""
    p = 1
    while p < MAX_POOL and 2 * p <= cells * (1.0 + 1e-9):
        p *= 2
    return p


@njit(cache=True, inline="always")
def _quantise(share):
    """``share`` in [0, 1] rounded to a step of 1 / POOLED_LEVELS, as float32."""
    return np.float32(math.floor(share * POOLED_LEVELS + 0.5)) / np.float32(POOLED_LEVELS)


@njit(cache=True, inline="always")
def _pooled(i, fx, fy, p, known, occ, searched, nr, nc, tcols, map_value):
    """(map, searched) values of the p x p block of env i's cells centred on (fx, fy)
    (cell units; p = 1 is the cell under the point): the map is occupied where a known
    cell of the block is (or the block leaves the grid), else free where a cell is
    known, else unknown, as a map of the crop's coarser cells would mark it (on a
    0.05 m map 36 LiDAR rays leave most cells of a block unknown, so a known share
    there would read as unknown what they crossed); searched is the searched share."""
    r0 = int(math.floor(fy + 0.5 - 0.5 * p))
    c0 = int(math.floor(fx + 0.5 - 0.5 * p))
    r1 = r0 + p - 1
    c1 = c0 + p - 1
    outside = r0 < 0 or c0 < 0 or r1 >= nr or c1 >= nc
    r0 = max(r0, 0)
    c0 = max(c0, 0)
    r1 = min(r1, nr - 1)
    c1 = min(c1, nc - 1)
    if r0 > r1 or c0 > c1:
        return map_value[2], np.float32(0.0)
    nk, no, ns = box_counts(known, occ, searched, i, r0, r1, c0, c1, tcols)
    area = p * p
    seen = _quantise(ns / area)
    if outside or no > 0:
        return map_value[2], seen
    return (map_value[1] if nk > 0 else map_value[0]), seen


_U1 = np.uint64(1)
_U3 = np.uint64(3)
_U7 = np.uint64(7)
_U63 = np.uint64(63)
_OUTSIDE = np.uint64(64)  # flag of a sample's bit code: the sample lies outside the grid


@njit(cache=True, inline="always")
def _point_row(kn, oc, se, x, y, dx, dy, nr, nc, tcols, map_row, searched_row, map_value, cells):
    """Crop row of point samples: sample b reads the cell under (x + b dx, y + b dy)
    (cell units) of one env's planes ``kn``, ``oc``, ``se`` (uint64 words) into
    ``map_row[b]`` and ``searched_row[b]``; a cell outside the grid reads as occupied /
    unsearched. ``cells`` (uint64 (2, S)) is scratch for the samples' words and bit
    codes: a first loop that only computes them, with no load, LLVM vectorises; the
    second then reads the planes. (In one loop the loads, gathers whose addresses LLVM
    cannot bound, kept the whole sample scalar.)"""
    words = cells[0]
    codes = cells[1]
    unr = unsigned(nr)
    unc = unsigned(nc)
    utc = unsigned(tcols)
    for b in range(map_row.shape[0]):
        r = unsigned(math.floor(y + b * dy))
        c = unsigned(math.floor(x + b * dx))
        inside = (r < unr) & (c < unc)
        r = r if inside else np.uint64(0)
        c = c if inside else np.uint64(0)
        words[b] = (r >> _U3) * utc + (c >> _U3)
        codes[b] = (((r & _U7) << _U3) | (c & _U7)) | (np.uint64(0) if inside else _OUTSIDE)
    for b in range(map_row.shape[0]):
        word = words[b]
        code = codes[b]
        bit = code & _U63
        k = (kn[word] >> bit) & _U1
        o = (oc[word] >> bit) & _U1
        seen = (se[word] >> bit) & _U1
        inside = code < _OUTSIDE
        value = (map_value[2] if o else map_value[1]) if k else map_value[0]
        map_row[b] = value if inside else map_value[2]
        searched_row[b] = np.float32(seen) if inside else np.float32(0.0)


@njit(cache=True, inline="always")
def _crop_env(i, env, ws, planes, crop_size, crop_res, scales, pooled, map_value, max_steps, map_crop, searched_crop,
              time_frac, cells):
    """Env i's crops, one channel per scale, and its elapsed-time fraction (see
    ``observe``); ``cells`` is ``_point_row``'s scratch."""
    half = crop_size / 2.0 - 0.5
    known = planes.known
    occ = planes.occupied
    searched = planes.searched
    w = env.world[i]
    rs = ws.res[w]
    ox = ws.origin[w, 0]
    oy = ws.origin[w, 1]
    nr = ws.rows[w]
    nc = ws.cols[w]
    tcols = (nc + 7) >> 3
    ct = math.cos(env.pose[i, 2])
    st = math.sin(env.pose[i, 2])
    px = env.pose[i, 0]
    py = env.pose[i, 1]
    time_frac[i, 0] = env.t[i] / max_steps
    for s in range(scales.shape[0]):
        cs = crop_res * scales[s]
        p = pool_side(cs / rs) if pooled else 1
        # crop cell (a, b) -> world point p0 + a * da + b * db, in cell units
        x0 = (px + half * cs * ct - half * cs * st - ox) / rs
        y0 = (py + half * cs * st + half * cs * ct - oy) / rs
        dax = -cs * ct / rs
        day = -cs * st / rs
        dbx = cs * st / rs
        dby = -cs * ct / rs
        for a in range(crop_size):
            if p == 1:
                _point_row(known[i], occ[i], searched[i], x0 + a * dax, y0 + a * day, dbx, dby, nr, nc, tcols,
                           map_crop[i, s, a], searched_crop[i, s, a], map_value, cells)
                continue
            for b in range(crop_size):
                fx = x0 + a * dax + b * dbx
                fy = y0 + a * day + b * dby
                map_crop[i, s, a, b], searched_crop[i, s, a, b] = _pooled(
                    i, fx, fy, p, known, occ, searched, nr, nc, tcols, map_value)


@njit(cache=True, inline="always")
def _crop_settings(crops):
    """The settings of the ``Crops`` group (size, resolution, scales, pooled, map value,
    max steps), for unpacking before a parallel loop."""
    return crops.size, crops.resolution, crops.scales, crops.pooled, crops.map_value, crops.max_steps


@njit(parallel=True, cache=True)
def observe(ids, env, ws, planes, crops):
    """For the envs ``ids``: egocentric crops of the robot map and the searched layer,
    rotated so that crop row 0 lies ahead of the robot and column 0 to its left, one
    channel per scale; and the elapsed-time fraction. Each crop cell reads the world
    cell under its centre or, with ``pooled``, the block of cells it spans
    (``_pooled``; point-sampling a 2 m cell misses three of four 0.5 m walls across it).
    Cells outside the grid read as occupied / unsearched (``crops``: the settings and
    the arrays written, ``state.Crops``)."""
    crop_size, crop_res, scales, pooled, map_value, max_steps = _crop_settings(crops)
    map_crop = crops.map
    searched_crop = crops.searched
    time_frac = crops.time
    scratch = crops.cells
    # The samples wait on the plane words in turn: load the next env's ahead.
    reach = _crop_reach(ws, crops)
    for j in prange(ids.shape[0]):
        if reach > 0 and j + 1 < ids.shape[0]:
            _prefetch_env(ids[j + 1], env, ws, planes, reach)
        _crop_env(ids[j], env, ws, planes, crop_size, crop_res, scales, pooled, map_value, max_steps, map_crop,
                  searched_crop, time_frac, scratch[get_thread_id()])


@njit(cache=True)
def clip_actions(actions, out, limits):
    """Copy (v, w) ``actions`` (N, 2) into ``out`` clipped to ``limits`` ((2, 2): lows,
    highs); False as soon as one is not finite (``out`` then half written). One pass
    in place of numpy's three, which after a step find nothing in the cache."""
    for i in range(actions.shape[0]):
        for k in range(2):
            a = actions[i, k]
            if not math.isfinite(a):
                return False
            out[i, k] = min(max(a, limits[0, k]), limits[1, k])
    return True


def params_vector(config) -> np.ndarray:
    """The float64 ``params`` vector of a SimConfig."""
    p = np.zeros(N_PARAMS, dtype=np.float64)
    p[P_DT] = config.dt
    p[P_RADIUS] = config.robot_radius
    p[P_SUBSTEP] = config.substep_fraction
    p[P_LIDAR_RANGE] = config.lidar_range
    p[P_CAM_RANGE] = config.camera_range
    p[P_COS_HALF_FOV] = math.cos(config.camera_fov / 2)
    p[P_PENALTY] = config.collision_penalty
    p[P_MAX_STEPS] = config.max_steps
    p[P_RANDOM_START] = 1.0 if config.random_start else 0.0
    p[P_V_MAX] = config.v_max
    p[P_W_MAX] = config.w_max
    return p
