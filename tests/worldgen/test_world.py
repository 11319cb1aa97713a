"""World: frame conversions, derived maps against hand-computed values, validation."""

import math

import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.worldgen.world import (
    World,
    _nearest_marked_pose,
    disc_fits,
    disc_footprint,
    keep_reachable,
    nearest_start,
    point_on,
)


def box(h, w, wall=1):
    g = np.zeros((h, w), np.uint8)
    g[:wall, :] = g[-wall:, :] = g[:, :wall] = g[:, -wall:] = 1
    return g


def test_footprint_robot_radius_at_half_metre_is_a_plus():
    # Radius 0.35 m, 0.5 m cells: the side neighbours' squares are 0.25 m away (< 0.35),
    # the diagonal ones 0.5 * sqrt(0.5) = 0.354 m away (> 0.35).
    foot = disc_footprint(0.35, 0.5)
    assert foot.tolist() == [[False, True, False], [True, True, True], [False, True, False]]


def test_footprint_start_radius_covers_the_three_by_three():
    # Radius 0.5 m: diagonals at 0.354 m are inside, the next ring starts at 0.75 m.
    assert disc_footprint(0.5, 0.5).all() and disc_footprint(0.5, 0.5).shape == (3, 3)


def test_footprint_at_fine_resolution_matches_a_slow_count():
    radius, res = 0.35, 0.05
    foot = disc_footprint(radius, res)
    k = foot.shape[0] // 2
    slow = np.zeros_like(foot)
    for dr in range(-k, k + 1):
        for dc in range(-k, k + 1):
            # nearest point of the square [dc-1/2, dc+1/2] x [dr-1/2, dr+1/2] to the origin
            nx = max(abs(dc) - 0.5, 0) * res
            ny = max(abs(dr) - 0.5, 0) * res
            slow[dr + k, dc + k] = math.hypot(nx, ny) < radius
    assert np.array_equal(foot, slow)


def test_disc_fits_treats_outside_as_occupied():
    g = np.zeros((3, 5), np.uint8)
    fits = disc_fits(g, 0.35, 0.5)
    # Only cells whose four side neighbours are inside the grid fit.
    assert fits.tolist() == [[False] * 5, [False, True, True, True, False], [False] * 5]


def test_clearance_is_centre_distance_to_nearest_wall_centre():
    g = box(7, 9)
    w = World(g, 0.5, (0, 0), (2.25, 1.75, 0))
    # Cell (3, 4) is the centre: 3 cells from the top/bottom walls, 4 from the sides.
    assert w.clearance[3, 4] == pytest.approx(1.5)
    assert w.clearance[1, 1] == pytest.approx(0.5)
    assert w.clearance[0, 0] == 0.0


def test_reachable_region_and_area_by_hand():
    # Two rooms 5x5 free cells each, joined by a door one cell wide: the robot
    # (0.7 m wide) cannot pass a 0.5 m door, so only the first room is reachable.
    g = np.ones((7, 13), np.uint8)
    g[1:6, 1:6] = 0
    g[1:6, 7:12] = 0
    g[3, 6] = 0
    w = World(g, 0.5, (0, 0), (1.75, 1.75, 0))
    # A cell fits when its 4 side neighbours are free: in room one that is the inner
    # 3x3, plus (3, 5) whose right neighbour is the door cell.
    assert np.count_nonzero(w.reachable) == 9 + 1  # the 3x3 core plus the cell at the door (3, 5)
    # Coverage counts free cells 8-joined to the reachable ones: both rooms and the door.
    assert w.reachable_area_m2 == pytest.approx((25 + 25 + 1) * 0.25)
    wide = g.copy()
    wide[2:5, 6] = 0  # a 1.5 m door
    w2 = World(wide, 0.5, (0, 0), (1.75, 1.75, 0))
    assert w2.reachable[3, 9] and not w.reachable[3, 9]


def test_keep_reachable_fills_unreachable_pockets():
    g = box(10, 10)
    g[:, 6] = 1  # a wall splitting off a pocket on the right
    w = World(g, 0.5, (0, 0), (1.75, 2.25, 0))
    kept = keep_reachable(w)
    assert np.count_nonzero(kept.grid == 0) == 8 * 5
    assert kept.free_area_m2 == kept.reachable_area_m2 == pytest.approx(40 * 0.25)


def test_frame_conversions_follow_the_convention():
    w = World(box(10, 20), 0.5, (-3.0, 2.0), (0.0, 4.5, 0.0))
    assert w.cell_of(-3.0 + 0.74, 2.0 + 0.26) == (0, 1)
    assert w.centre_of(0, 1) == (-3.0 + 0.75, 2.0 + 0.25)
    assert w.size_m == (10.0, 5.0)


def test_start_without_clearance_is_refused():
    with pytest.raises(AutosearchError, match="not in free space"):
        World(box(10, 10), 0.5, (0, 0), (0.6, 0.6, 0))  # next to the wall


def test_bad_grids_are_refused():
    with pytest.raises(AutosearchError, match="0 \\(free\\) or 1"):
        World(np.full((5, 5), 3, np.uint8), 0.5, (0, 0), (1, 1, 0))
    with pytest.raises(AutosearchError, match="resolution must be between"):
        World(box(10, 10), 0.0, (0, 0), (1, 1, 0))
    with pytest.raises(AutosearchError, match="exceeds the limit"):
        World(np.zeros((5000, 2), np.uint8), 0.5)


def test_nearest_start_moves_to_closest_allowed_cell():
    g = box(10, 10)
    x, y, yaw = nearest_start(g, 0.5, (0.0, 0.0), 0.0, 0.0, 1.0)
    # Cells (2, 2) are the first with a free 3x3 around them: centre (1.25, 1.25).
    assert (x, y, yaw) == (1.25, 1.25, 1.0)
    with pytest.raises(AutosearchError, match="no free start"):
        nearest_start(np.ones((5, 5), np.uint8), 0.5, (0, 0), 0, 0)


def test_grid_is_read_only():
    w = World(box(10, 10), 0.5, (0, 0), (2.25, 2.25, 0))
    with pytest.raises(ValueError):
        w.grid[0, 0] = 0


def test_point_on_a_marked_cell_and_off_the_grid():
    # 0.5 m cells, lower-left corner at (1, -2): (2.2, -1.4) is column floor(1.2 / 0.5) = 2,
    # row floor(0.6 / 0.5) = 1. (0.9, -1.4) is column -1: off the grid, not the last column.
    mask = np.zeros((4, 4), bool)
    mask[1, 2] = mask[1, 3] = True
    assert point_on(mask, 0.5, (1.0, -2.0), 2.2, -1.4)
    assert not point_on(mask, 0.5, (1.0, -2.0), 2.2, -0.9)  # row 2, unmarked
    assert not point_on(mask, 0.5, (1.0, -2.0), 0.9, -1.4)
    assert not point_on(mask, 0.5, (1.0, -2.0), 3.1, -1.4)  # column 4: past the east edge


def test_nearest_marked_pose_keeps_the_point_or_takes_the_first_nearest_centre():
    mask = np.zeros((3, 3), bool)
    mask[0, 0] = mask[2, 2] = True
    # The point's own cell (2, 2) is marked: the point itself, as floats.
    assert _nearest_marked_pose(mask, 1.0, (0.0, 0.0), 2.7, 2.1, 0.5) == (2.7, 2.1, 0.5)
    # Cell (1, 1) is 2 (squared) from both marked cells: the first in row-major order,
    # (0, 0), whose centre is (0.5, 0.5).
    assert _nearest_marked_pose(mask, 1.0, (0.0, 0.0), 1.5, 1.5, 0.5) == (0.5, 0.5, 0.5)
