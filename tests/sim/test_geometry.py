"""LiDAR, line of sight, camera and collision kernels against the slow references."""

import math

import numpy as np
import pytest

from toolkit.sim.bits import EMPTY_BOX, pack_plane, plane_words, unpack_plane
from toolkit.sim.geometry import cast_ray, disc_collides
from toolkit.sim.sensors import CAMERA_SLOPES, camera_sweep, lidar_scan
from tests.sim.reference import disc_hits, ray_cells, ray_hit, visible_cells


def random_grid(seed, rows=14, cols=17, p=0.18):
    rng = np.random.default_rng(seed)
    return (rng.random((rows, cols)) < p).astype(np.uint8)


def free_point(grid, rng):
    while True:
        r, c = rng.integers(grid.shape[0]), rng.integers(grid.shape[1])
        if not grid[r, c]:
            return c + rng.uniform(0.05, 0.95), r + rng.uniform(0.05, 0.95)


def kernel_ray(grid, px, py, dx, dy, max_t):
    rows, cols = grid.shape
    known = np.zeros(plane_words(rows, cols), np.uint64)
    occ = np.zeros_like(known)
    d = cast_ray(pack_plane(grid), 0, rows, cols, (cols + 7) // 8, px, py, dx, dy, max_t, known, occ)
    return d, unpack_plane(known, rows, cols), unpack_plane(occ, rows, cols)


@pytest.mark.parametrize("seed", range(6))
def test_lidar_distance_and_map_match_reference(seed):
    grid = random_grid(seed)
    rng = np.random.default_rng(100 + seed)
    for _ in range(40):
        px, py = free_point(grid, rng)
        a = rng.uniform(-math.pi, math.pi)
        dx, dy = math.cos(a), math.sin(a)
        max_t = rng.choice([3.0, 50.0])
        d, known, occ = kernel_ray(grid, px, py, dx, dy, max_t)
        ref_d, cell = ray_hit(grid, px, py, dx, dy, max_t)
        assert d == pytest.approx(ref_d, abs=1e-9)
        crossed = ray_cells(grid, px, py, dx, dy, ref_d if cell is None else ref_d + 1e-12)
        expected_known = {rc for rc in crossed if not grid[rc]} | ({cell} if cell else set())
        assert set(zip(*np.nonzero(known))) == expected_known
        assert set(zip(*np.nonzero(occ))) == ({cell} if cell else set())


def test_lidar_box_covers_every_cell_it_marks():
    # The box lets a reset clear only the tiles a scan may have marked: it must cover
    # every known cell, and stay within a few cells of them (rays start at the robot).
    for seed in range(20):
        grid = random_grid(seed, 30, 40, 0.05)
        rng = np.random.default_rng(400 + seed)
        rows, cols = grid.shape
        known = np.zeros(plane_words(rows, cols), np.uint64)
        occ = np.zeros_like(known)
        box = np.array(EMPTY_BOX, np.int64)
        beams = np.sort(rng.uniform(0, 2 * math.pi, 12))
        dirs = np.stack([np.cos(beams), np.sin(beams)], axis=1)
        for _ in range(3):
            px, py = free_point(grid, rng)
            lidar_scan(pack_plane(grid), 0, rows, cols, (cols + 7) // 8, px, py, rng.uniform(-3, 3), dirs,
                       rng.choice([4.0, 100.0]), known, occ, np.zeros((1, 12), np.float32), 0, 0.5, 50.0, box)
        r, c = np.nonzero(unpack_plane(known, rows, cols))
        assert box[0] <= r.min() and r.max() <= box[1] and box[2] <= c.min() and c.max() <= box[3]
        assert box[0] >= r.min() - 3 and box[1] <= r.max() + 3 and box[2] >= c.min() - 3 and box[3] <= c.max() + 3


def test_lidar_by_hand():
    # A wall in column 5; from (1.5, 2.5) straight along +x the ray enters it at x = 5.
    grid = np.zeros((5, 8), np.uint8)
    grid[:, 5] = 1
    d, known, occ = kernel_ray(grid, 1.5, 2.5, 1.0, 0.0, 100.0)
    assert d == 3.5
    assert known[2].tolist() == [False, True, True, True, True, True, False, False]
    assert np.argwhere(occ).tolist() == [[2, 5]]
    # Along -x it leaves the grid at x = 0 after 1.5 cells; nothing is hit.
    d, known, occ = kernel_ray(grid, 1.5, 2.5, -1.0, 0.0, 100.0)
    assert d == 1.5 and not occ.any() and known[2, :2].all()
    # Range-limited: 2 cells reach into cell 3 (entered at 1.5 < 2), not cell 4.
    d, known, _ = kernel_ray(grid, 1.5, 2.5, 1.0, 0.0, 2.0)
    assert d == 2.0 and known[2].tolist() == [False, True, True, True, False, False, False, False]


def test_ray_through_a_corner_passes_between_diagonal_cells():
    # Occupied (1, 2) and (2, 1) touch at the corner (2, 2); a 45-degree ray from the
    # centre of (1, 1) passes exactly through that corner, crossing neither interior.
    grid = np.zeros((5, 5), np.uint8)
    grid[1, 2] = grid[2, 1] = 1
    s = math.sqrt(0.5)
    d, known, occ = kernel_ray(grid, 1.5, 1.5, s, s, 100.0)
    assert not occ.any()
    assert d == pytest.approx(3.5 * math.sqrt(2))
    assert set(zip(*np.nonzero(known))) == {(1, 1), (2, 2), (3, 3), (4, 4)}
    assert (3, 3) in sweep(grid, 1.5, 1.5, math.pi / 4, 3.0)  # the camera sees through it too


def sweep(grid, px, py, yaw, range_cells, fov=math.pi / 2):
    rows, cols = grid.shape
    searched = np.zeros(plane_words(rows, cols), np.uint64)
    new = camera_sweep(pack_plane(grid), 0, rows, cols, (cols + 7) // 8, px, py, yaw, range_cells, math.cos(fov / 2), searched,
                       np.empty((2, 2, CAMERA_SLOPES)))
    cells = unpack_plane(searched, rows, cols)
    assert new == cells.sum()
    return set(zip(*np.nonzero(cells)))


@pytest.mark.parametrize("seed", range(6))
def test_camera_cells_match_reference(seed):
    grid = random_grid(seed, 24, 24, 0.12)
    rng = np.random.default_rng(200 + seed)
    for _ in range(8):
        px, py = free_point(grid, rng)
        yaw = rng.uniform(-math.pi, math.pi)
        fov = rng.choice([math.pi / 2, math.pi / 3, 2 * math.pi])
        assert sweep(grid, px, py, yaw, 10.0, fov) == visible_cells(grid, px, py, yaw, 10.0, fov)


def test_camera_occlusion_by_a_wall_corner():
    # Robot at (1.5, 1.5) looking along +x with a 90-degree FOV, range 6 cells. The
    # occupied block [3, 5) x [3, 5) has its near corner at (3, 3): cells behind it
    # along the 45-degree diagonal, e.g. (5, 5), are hidden.
    grid = np.zeros((8, 8), np.uint8)
    grid[3:5, 3:5] = 1
    seen = sweep(grid, 1.5, 1.5, 0.0, 6.0)
    assert seen == visible_cells(grid, 1.5, 1.5, 0.0, 6.0, math.pi / 2)
    assert (5, 5) not in seen and (4, 6) not in seen  # behind the block
    assert (2, 5) in seen and (1, 6) in seen  # beside it, in the clear
    assert (5, 1) not in seen  # 90 degrees off the heading: outside a 90-degree FOV
    # The robot stands on the centre of (1, 1): distance 0 counts as inside the FOV.
    assert (1, 1) in seen
    # (2, 4) is seen: the segment to its centre (4.5, 2.5) is at y = 2 < 3 when x = 3
    # and below y = 3 all the way to its end.
    assert (2, 4) in seen
    # (3, 2), centre (2.5, 3.5), is 63 degrees off the heading: outside the FOV.
    assert (3, 2) not in seen


def test_camera_respects_range_and_skips_occupied():
    grid = np.zeros((3, 20), np.uint8)
    grid[1, 10] = 1
    seen = sweep(grid, 0.5, 1.5, 0.0, 5.0)
    # Centres within 5 cells along row 1: columns 0 (under the robot) to 5.
    assert {(1, c) for c in range(0, 6)} <= seen and (1, 6) not in seen
    assert (1, 10) not in sweep(grid, 8.5, 1.5, 0.0, 5.0)


@pytest.mark.parametrize("seed", range(4))
def test_disc_collision_matches_reference(seed):
    grid = random_grid(seed, 10, 12, 0.1)
    rng = np.random.default_rng(300 + seed)
    for _ in range(300):
        px, py = rng.uniform(-0.5, 12.5), rng.uniform(-0.5, 10.5)
        radius = rng.choice([0.7, 1.3])
        assert disc_collides(pack_plane(grid), 0, 10, 12, px, py, radius) == disc_hits(grid, px, py, radius)


@pytest.mark.parametrize("seed", range(3))
def test_disc_collision_at_fine_cells_matches_reference(seed):
    # the robot at 0.1 m cells: a 3.5-cell radius, boxes of up to 8 x 8 cells over four
    # tiles, the grid's edges inside and outside tiles (37 x 45 cells)
    grid = random_grid(seed, 37, 45, 0.01)
    rng = np.random.default_rng(500 + seed)
    walls = pack_plane(grid)
    hits = 0
    for _ in range(600):
        px, py = rng.uniform(-1.0, 46.0), rng.uniform(-1.0, 38.0)
        expected = disc_hits(grid, px, py, 3.5)
        assert disc_collides(walls, 0, 37, 45, px, py, 3.5) == expected
        hits += expected
    assert 100 < hits < 500  # both outcomes, many times


def test_disc_touching_a_wall_does_not_collide():
    grid = np.zeros((4, 4), np.uint8)
    grid[:, 3] = 1
    assert not disc_collides(pack_plane(grid), 0, 4, 4, 2.3, 2.0, 0.7)  # edge at x = 3.0 exactly
    assert disc_collides(pack_plane(grid), 0, 4, 4, 2.31, 2.0, 0.7)
