"""Batched step, reset and observation kernels: one ``prange`` iteration per env.

Every env reads only its own rows of the state and the shared read-only world arrays,
and draws from its own random stream, so results do not depend on the thread count.
"""

import math

import numpy as np
from numba import njit, prange

from toolkit.sim.bits import clear_box, empty_box, prefetch_box, tile_index, widen_box
from toolkit.sim.motion import move
from toolkit.sim.rng import uniform
from toolkit.sim.sensors import camera_sweep, lidar_scan

# Indices of the float64 ``params`` vector (scalars of SimConfig the kernels need).
P_DT, P_RADIUS, P_SUBSTEP, P_LIDAR_RANGE, P_CAM_RANGE, P_COS_HALF_FOV, P_PENALTY, P_MAX_STEPS, P_RANDOM_START = range(9)
N_PARAMS = 9


@njit(cache=True, inline="always")
def _sense(i, w, pose, grids, offset, rows, cols, res, origin, params, beam_angles, known, occ, searched, lidar,
           touched):
    """Camera then LiDAR at env i's pose; widens ``touched[i]`` over the cells they may
    mark; returns newly searched cells."""
    rs = res[w]
    gx = (pose[i, 0] - origin[w, 0]) / rs
    gy = (pose[i, 1] - origin[w, 1]) / rs
    tcols = (cols[w] + 7) >> 3
    cam = params[P_CAM_RANGE] / rs
    new = camera_sweep(grids, offset[w], rows[w], cols[w], tcols, gx, gy, pose[i, 2], cam,
                       params[P_COS_HALF_FOV], searched[i])
    widen_box(touched[i], int(math.floor(gy - cam)) - 1, int(math.floor(gy + cam)) + 1,
              int(math.floor(gx - cam)) - 1, int(math.floor(gx + cam)) + 1)
    lidar_scan(grids, offset[w], rows[w], cols[w], tcols, gx, gy, pose[i, 2], beam_angles,
               params[P_LIDAR_RANGE] / rs, known[i], occ[i], lidar, i, rs, params[P_LIDAR_RANGE], touched[i])
    return new


@njit(parallel=True, cache=True)
def reset_envs(mask, next_world, next_start, world, pose, t, searched_cells, path_m, rng,
               grids, offset, rows, cols, res, origin, start, start_cells, start_offset,
               params, beam_angles, known, occ, searched, lidar, last_action, touched):
    """Start a new episode in every env with ``mask`` set: world ``next_world[i]``, pose
    ``next_start[i]`` unless it is NaN, else the world's start (or a random reachable
    cell and heading when random starts are on); clear its layers (the tiles of
    ``touched[i]`` on its last world) and sense once."""
    for i in prange(mask.shape[0]):
        if not mask[i]:
            continue
        last = world[i]
        clear_box(known[i], touched[i], rows[last], cols[last])
        clear_box(occ[i], touched[i], rows[last], cols[last])
        clear_box(searched[i], touched[i], rows[last], cols[last])
        empty_box(touched[i])
        w = next_world[i]
        world[i] = w
        if not math.isnan(next_start[i, 0]):
            pose[i, 0] = next_start[i, 0]
            pose[i, 1] = next_start[i, 1]
            pose[i, 2] = next_start[i, 2]
        elif params[P_RANDOM_START] != 0.0:
            n = start_offset[w + 1] - start_offset[w]
            k = start_cells[start_offset[w] + min(int(uniform(rng, i) * n), n - 1)]
            pose[i, 0] = origin[w, 0] + (k % cols[w] + 0.5) * res[w]
            pose[i, 1] = origin[w, 1] + (k // cols[w] + 0.5) * res[w]
            pose[i, 2] = uniform(rng, i) * 2.0 * math.pi - math.pi
        else:
            pose[i, 0] = start[w, 0]
            pose[i, 1] = start[w, 1]
            pose[i, 2] = start[w, 2]
        t[i] = 0
        path_m[i] = 0.0
        last_action[i, 0] = 0.0
        last_action[i, 1] = 0.0
        searched_cells[i] = _sense(i, w, pose, grids, offset, rows, cols, res, origin, params, beam_angles,
                                   known, occ, searched, lidar, touched)


@njit(parallel=True, cache=True)
def step_envs(actions, world, pose, t, searched_cells, path_m,
              grids, offset, rows, cols, res, origin, reachable_m2,
              params, beam_angles, known, occ, searched, lidar,
              reward, terminated, truncated, done, ep_stats, touched):
    """Advance every env one step with ``actions`` (N, 2) = clipped (v, w).

    Writes reward (newly searched m² / dt, or the collision penalty), terminated
    (collision), truncated (step limit), done = either, and for done envs the finished
    episode's statistics in ``ep_stats`` (N, 7): searched m², coverage, duration s, path
    m, collisions, search speed m²/s, world index.
    """
    dt = params[P_DT]
    max_steps = int(params[P_MAX_STEPS])
    for i in prange(actions.shape[0]):
        w = world[i]
        rs = res[w]
        hit, dist = move(pose, i, actions[i, 0], actions[i, 1], dt, params[P_SUBSTEP] * rs, grids, offset[w],
                         rows[w], cols[w], rs, origin[w, 0], origin[w, 1], params[P_RADIUS])
        path_m[i] += dist
        t[i] += 1
        # Sense even after a collision: the final observation then matches the final
        # pose, and what the camera saw before the crash counts as searched.
        new = _sense(i, w, pose, grids, offset, rows, cols, res, origin, params, beam_angles,
                     known, occ, searched, lidar, touched)
        searched_cells[i] += new
        reward[i] = params[P_PENALTY] if hit else new * rs * rs / dt
        terminated[i] = hit
        truncated[i] = (not terminated[i]) and t[i] >= max_steps
        done[i] = terminated[i] or truncated[i]
        if done[i]:
            area = searched_cells[i] * rs * rs
            duration = t[i] * dt
            ep_stats[i, 0] = area
            ep_stats[i, 1] = area / reachable_m2[w] if reachable_m2[w] > 0 else 0.0
            ep_stats[i, 2] = duration
            ep_stats[i, 3] = path_m[i]
            ep_stats[i, 4] = 1.0 if terminated[i] else 0.0
            ep_stats[i, 5] = area / duration
            ep_stats[i, 6] = w


@njit(parallel=True, cache=True)
def observe(world, pose, t, grids, offset, rows, cols, res, origin, known, occ, searched,
            crop_size, crop_res, scales, map_value, max_steps, map_crop, searched_crop, time_frac):
    """Egocentric crops of the robot map and the searched layer, rotated so that crop
    row 0 lies ahead of the robot and column 0 to its left, one channel per scale; and
    the elapsed-time fraction. Cells outside the grid read as occupied / unsearched."""
    half = crop_size / 2.0 - 0.5
    for i in prange(world.shape[0]):
        w = world[i]
        rs = res[w]
        ox = origin[w, 0]
        oy = origin[w, 1]
        nr = rows[w]
        nc = cols[w]
        tcols = (nc + 7) >> 3
        ct = math.cos(pose[i, 2])
        st = math.sin(pose[i, 2])
        px = pose[i, 0]
        py = pose[i, 1]
        time_frac[i, 0] = t[i] / max_steps
        for s in range(scales.shape[0]):
            cs = crop_res * scales[s]
            # crop cell (a, b) -> world point p0 + a * da + b * db, in cell units
            x0 = (px + half * cs * ct - half * cs * st - ox) / rs
            y0 = (py + half * cs * st + half * cs * ct - oy) / rs
            dax = -cs * ct / rs
            day = -cs * st / rs
            dbx = cs * st / rs
            dby = -cs * ct / rs
            # The sample loop waits on each plane word in turn, and at fine cells most
            # miss the cache (the other envs' steps evicted them): load the crop's tiles
            # ahead, unless the samples are sparser than tiles.
            if cs <= 8 * rs:
                e = int(crop_size * cs / rs * 0.71) + 2  # half the crop's diagonal, cells
                gx = int((px - ox) / rs)
                gy = int((py - oy) / rs)
                for plane in (known, occ, searched):
                    prefetch_box(plane, i, gy - e, gy + e, gx - e, gx + e, nr, nc)
            for a in range(crop_size):
                for b in range(crop_size):
                    c = int(math.floor(x0 + a * dax + b * dbx))
                    r = int(math.floor(y0 + a * day + b * dby))
                    if r < 0 or c < 0 or r >= nr or c >= nc:
                        map_crop[i, s, a, b] = map_value[2]
                        searched_crop[i, s, a, b] = 0.0
                        continue
                    word, mask = tile_index(r, c, tcols)
                    if known[i, word] & mask:
                        map_crop[i, s, a, b] = map_value[2] if occ[i, word] & mask else map_value[1]
                    else:
                        map_crop[i, s, a, b] = map_value[0]
                    searched_crop[i, s, a, b] = 1.0 if searched[i, word] & mask else 0.0


def params_vector(config, random_start: bool) -> np.ndarray:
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
    p[P_RANDOM_START] = 1.0 if random_start else 0.0
    return p
