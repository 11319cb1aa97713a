"""The shadowcasting camera kernel against the slow visibility reference: random grids,
positions (fractional, and on cell centres, edges and corners), headings, ranges and
fields of view; corridors one cell wide; robots beside the grid's edge."""

import math

import numpy as np
import pytest

from tests.sim.reference import visible_cells
from toolkit.sim.bits import pack_plane, plane_words, unpack_plane
from toolkit.sim.sensors import camera_sweep


def sweep(grid, px, py, yaw, range_cells, fov, searched=None):
    """(newly searched count, searched plane as a bool (rows, cols) array)."""
    rows, cols = grid.shape
    plane = np.zeros(plane_words(rows, cols), np.uint64) if searched is None else searched
    # room for the two intervals of the view's first column: a sweep with more takes
    # the growing path
    new = camera_sweep(pack_plane(grid), 0, rows, cols, (cols + 7) // 8, px, py, yaw, range_cells, math.cos(fov / 2),
                       plane, np.empty((2, 2, 2)))
    return new, unpack_plane(plane, rows, cols)


def as_set(cells):
    return set(zip(*np.nonzero(cells)))


def random_case(rng):
    """A grid and a robot pose in one of its free cells (None when all is occupied)."""
    rows, cols = (int(n) for n in rng.integers(1, 31, 2))
    grid = (rng.random((rows, cols)) < rng.choice([0.0, 0.05, 0.15, 0.3, 0.5])).astype(np.uint8)
    layout = rng.random()
    if layout < 0.1:  # a corridor one cell wide along a row or a column
        grid[:] = 1
        if rng.random() < 0.5:
            grid[rng.integers(rows), :] = 0
        else:
            grid[:, rng.integers(cols)] = 0
    elif layout < 0.15:  # a diagonal staircase: free cells that touch only at corners
        grid[:] = 1
        for k in range(min(rows, cols)):
            grid[k, k] = 0
    free = np.argwhere(grid == 0)
    if len(free) == 0:
        return None
    if rng.random() < 0.3:  # beside the grid's edge
        edge = free[(free[:, 0] == free[:, 0].min()) | (free[:, 1] == free[:, 1].max())]
        r, c = edge[rng.integers(len(edge))]
    else:
        r, c = free[rng.integers(len(free))]
    where = rng.random()
    if where < 0.15:
        px, py = c + 0.5, r + 0.5  # a cell centre, as random starts place robots
    elif where < 0.35:
        px, py = c + rng.integers(0, 3) / 2, r + rng.integers(0, 3) / 2  # on edges and corners
    else:
        px, py = c + rng.uniform(0.01, 0.99), r + rng.uniform(0.01, 0.99)
    yaw = rng.choice([rng.uniform(-math.pi, math.pi), 0.0, math.pi / 4, math.pi / 2, math.pi, -3 * math.pi / 4])
    fov = rng.choice([2 * math.pi, math.pi / 2, math.pi / 3, math.pi, 1.5 * math.pi, rng.uniform(0.05, 2 * math.pi)])
    range_cells = rng.choice([rng.uniform(0.5, 12.0), 0.5, 1.0, 3.0, 10.0, 12.0])
    return grid, float(px), float(py), float(yaw), float(range_cells), float(fov)


def random_cases(rng, count):
    """``count`` cases of ``random_case`` (grids with a free cell)."""
    done = 0
    while done < count:
        case = random_case(rng)
        if case is not None:
            done += 1
            yield case


@pytest.mark.parametrize("seed", range(10))
def test_camera_matches_reference_on_random_grids(seed):
    rng = np.random.default_rng(1000 + seed)
    occluded = 0
    for case in random_cases(rng, 50):
        grid, px, py, yaw, range_cells, fov = case
        new, cells = sweep(grid, px, py, yaw, range_cells, fov)
        expected = visible_cells(grid, px, py, yaw, range_cells, fov)
        assert as_set(cells) == expected, case
        assert new == len(expected)
        in_view = visible_cells(np.zeros_like(grid), px, py, yaw, range_cells, fov)
        occluded += len(expected) < len({rc for rc in in_view if not grid[rc]})
    assert occluded >= 5  # the cases test line of sight (8 to 22 of 50 per seed hide cells)


def test_camera_sees_between_cells_that_touch_at_a_corner():
    # Occupied (1, 2) and (2, 1) touch at the corner (2, 2). From the centre of (1, 1)
    # the segment to the centre of (3, 3) runs along the diagonal through that corner,
    # crossing neither interior, so (2, 2), (3, 3) and (4, 4) are seen. (3, 4), centre
    # (4.5, 3.5), is behind (1, 2): at x = 2.1 the segment is at y = 1.9, inside it.
    grid = np.zeros((5, 5), np.uint8)
    grid[1, 2] = grid[2, 1] = 1
    new, cells = sweep(grid, 1.5, 1.5, 0.0, 5.0, 2 * math.pi)
    seen = as_set(cells)
    assert {(2, 2), (3, 3), (4, 4)} <= seen
    assert (3, 4) not in seen and (4, 3) not in seen
    assert seen == visible_cells(grid, 1.5, 1.5, 0.0, 5.0, 2 * math.pi)


def test_camera_on_a_cell_edge_sees_past_the_occupied_side():
    # The robot on the edge x = 3 between free (2, 2) and occupied (2, 3): the segment
    # to (2, 0) runs along y = 2.5 leftwards and touches (2, 3) only at its boundary.
    grid = np.zeros((5, 6), np.uint8)
    grid[2, 3] = 1
    _, cells = sweep(grid, 3.0, 2.5, math.pi, 4.0, math.pi / 2)
    assert cells[2, :3].all() and not cells[2, 3]
    assert as_set(cells) == visible_cells(grid, 3.0, 2.5, math.pi, 4.0, math.pi / 2)


def test_camera_many_gaps_in_a_forest_of_pillars():
    # Isolated pillars every 7 cells cut the view into many slope intervals (more than
    # the kernel's first buffer holds), over a range of 30 cells.
    grid = np.zeros((61, 61), np.uint8)
    grid[::7, ::7] = 1
    new, cells = sweep(grid, 30.3, 30.6, 0.3, 30.0, 2 * math.pi)
    expected = visible_cells(grid, 30.3, 30.6, 0.3, 30.0, 2 * math.pi)
    assert as_set(cells) == expected and new == len(expected)
    # 2771 free centres lie within range; the pillars hide about 1200 of them
    assert 1000 < new < 2771 - 500


def test_camera_counts_only_newly_searched_cells():
    rng = np.random.default_rng(7)
    grid = (rng.random((20, 20)) < 0.1).astype(np.uint8)
    grid[10, 10] = 0
    args = (10.4, 10.7, 0.5, 8.0, math.pi / 2)
    expected = visible_cells(grid, *args)
    # Half the grid's free cells searched before: only the rest of the view is new, and
    # what was searched stays so.
    before = (rng.random((20, 20)) < 0.5) & (grid == 0)
    plane = np.zeros(plane_words(20, 20), np.uint64)
    for r, c in zip(*np.nonzero(before)):
        plane[(r >> 3) * 3 + (c >> 3)] |= np.uint64(1) << np.uint64((r & 7) * 8 + (c & 7))
    new, cells = sweep(grid, *args, searched=plane)
    assert as_set(cells) == as_set(before) | expected
    assert new == len(expected - as_set(before)) > 0
    new, again = sweep(grid, *args, searched=plane)
    assert new == 0 and np.array_equal(again, cells)


@pytest.mark.parametrize("seed", range(6))
def test_camera_after_earlier_views_matches_reference(seed):
    # A robot's second view mostly overlaps its first: the sweep skips whole tiles of
    # cells searched before (and free), so the union of both reference views must come
    # out, and the count only the second view's new cells.
    rng = np.random.default_rng(2000 + seed)
    skipped = 0
    for case in random_cases(rng, 40):
        grid, px, py, yaw, range_cells, fov = case
        qx = min(max(px + rng.uniform(-0.6, 0.6), 0.0), grid.shape[1] - 1e-6)
        qy = min(max(py + rng.uniform(-0.6, 0.6), 0.0), grid.shape[0] - 1e-6)
        qyaw = yaw + rng.uniform(-0.6, 0.6)
        first = visible_cells(grid, px, py, yaw, range_cells, fov)
        second = visible_cells(grid, qx, qy, qyaw, range_cells, fov)
        _, cells = sweep(grid, px, py, yaw, range_cells, fov)
        plane = pack_plane(cells)
        new, cells = sweep(grid, qx, qy, qyaw, range_cells, fov, searched=plane)
        assert as_set(cells) == first | second, case
        assert new == len(second - first)
        skipped += len(second & first) >= 8
    assert skipped >= 5  # views that overlap by a tile's worth or more (5 to 13 of 40 per seed)


def test_camera_from_inside_an_occupied_cell_sees_nothing():
    grid = np.zeros((6, 6), np.uint8)
    grid[2, 2] = 1
    new, cells = sweep(grid, 2.5, 2.3, 0.0, 5.0, 2 * math.pi)
    assert new == 0 and not cells.any()
    assert visible_cells(grid, 2.5, 2.3, 0.0, 5.0, 2 * math.pi) == set()


def test_centre_range_matches_testing_every_centre():
    # The sweep finds the centres of a column whose slope lies in a live interval from a
    # guess corrected at both ends; it must agree with dividing at every centre, also
    # when an end is a centre's own slope or the float next to it.
    from toolkit.sim.sensors import _centre_range

    rng = np.random.default_rng(11)
    for _ in range(3000):
        pn = float(rng.choice([rng.uniform(0, 50), rng.integers(0, 50) / 2]))
        ut = float(rng.choice([rng.uniform(0.01, 30), rng.integers(1, 60) / 2]))
        n0 = int(math.floor(pn)) - int(rng.integers(0, 30))
        n1 = n0 + int(rng.integers(-1, 60))
        slopes = [((n + 0.5) - pn) / ut for n in range(n0, n1 + 1)]
        ends = []
        for _ in range(2):
            if slopes and rng.random() < 0.6:
                e = slopes[rng.integers(len(slopes))]
                e = float(np.nextafter(e, rng.choice([-2.0, 2.0]))) if rng.random() < 0.5 else e
            else:
                e = rng.uniform(-1, 1)
            ends.append(min(max(e, -1.0), 1.0))
        a, b = min(ends), max(ends)
        inside = [n for n, s in zip(range(n0, n1 + 1), slopes) if a <= s <= b]
        na, nb = _centre_range(a, b, ut, pn, n0, n1)
        assert list(range(na, nb + 1)) == inside, (a, b, ut, pn, n0, n1)
