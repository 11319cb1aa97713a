"""Sensor kernels for one env: LiDAR scan (with mapping) and camera coverage."""

import math

from numba import njit

from toolkit.sim.bits import get_bit, set_bit
from toolkit.sim.geometry import cast_ray, line_of_sight


@njit(cache=True)
def lidar_scan(grids, off, rows, cols, tcols, gx, gy, yaw, beam_angles, range_cells, known, occ, out, out_row, res, lidar_range):
    """Cast every beam from (gx, gy), write distances / ``lidar_range`` (in [0, 1]) into
    ``out[out_row]`` and mark the robot map."""
    for b in range(beam_angles.shape[0]):
        a = yaw + beam_angles[b]
        d = cast_ray(grids, off, rows, cols, tcols, gx, gy, math.cos(a), math.sin(a), range_cells, known, occ, True)
        out[out_row, b] = d * res / lidar_range


@njit(cache=True)
def camera_sweep(grids, off, rows, cols, tcols, gx, gy, yaw, range_cells, cos_half_fov, searched):
    """Mark as searched every ground-truth-free cell whose centre is within
    ``range_cells`` of (gx, gy), inside the field of view (angle to the heading at most
    half the FOV, i.e. cos >= ``cos_half_fov``) and in line of sight. Returns how many
    cells were newly searched."""
    hx = math.cos(yaw)
    hy = math.sin(yaw)
    r0 = max(int(math.floor(gy - range_cells)), 0)
    r1 = min(int(math.floor(gy + range_cells)), rows - 1)
    c0 = max(int(math.floor(gx - range_cells)), 0)
    c1 = min(int(math.floor(gx + range_cells)), cols - 1)
    r2 = range_cells * range_cells
    new = 0
    for r in range(r0, r1 + 1):
        dy = r + 0.5 - gy
        for c in range(c0, c1 + 1):
            dx = c + 0.5 - gx
            d2 = dx * dx + dy * dy
            if d2 > r2:
                continue
            if grids[off + r * cols + c] != 0 or get_bit(searched, r, c, tcols):
                continue
            if dx * hx + dy * hy < cos_half_fov * math.sqrt(d2):
                continue
            if line_of_sight(grids, off, rows, cols, gx, gy, r, c):
                set_bit(searched, r, c, tcols)
                new += 1
    return new
