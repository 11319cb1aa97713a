"""Pooled crops (``SimConfig.crop_pooling``): each coarse crop cell shows the block of
world cells it spans, against a slow reference written from the definition and a block
counted by hand."""

import math

import numpy as np
import pytest

from toolkit.sim.batch import BatchSim
from toolkit.sim.bits import pack_plane, plane_words
from toolkit.sim.config import SimConfig
from toolkit.sim.constants import POOLED_LEVELS
from toolkit.sim.kernels import pool_side
from toolkit.worldgen.world import World


def world(rows=40, cols=44, res=0.5):  # 20 m x 22 m at 0.5 m
    g = np.zeros((rows, cols), np.uint8)
    return World(g, res, (0.0, 0.0), (rows * res / 2, cols * res / 2, 0.0), name="open")


def set_planes(sim, known, occupied, searched):
    rows, cols = known.shape
    n = plane_words(rows, cols)
    for plane, cells in ((sim.known, known), (sim.occupied, occupied), (sim.searched, searched)):
        plane[0, :n] = pack_plane(cells)


def q(share):
    return math.floor(share * POOLED_LEVELS + 0.5) / POOLED_LEVELS


def slow_pooled_crop(known, occupied, searched, pose, size, cell, res):
    """By the definition: crop cell (a, b) centred (forward, left) = ((size/2 - 0.5 - a)
    cell, (size/2 - 0.5 - b) cell) in the robot frame; its block is the p x p world cells
    whose centres lie within p res / 2 of that point (half-open: (x - h, x + h]), p the
    largest power of two <= cell / res (at most 32). Map: 1 with a known occupied cell
    or a cell outside, else 0.5 with a known cell, else 0; searched: the share."""
    p = 1
    while p < 32 and 2 * p <= cell / res + 1e-9:
        p *= 2
    rows, cols = known.shape
    x0, y0, yaw = pose
    h = p * res / 2
    m = np.zeros((size, size))
    s = np.zeros((size, size))
    for a in range(size):
        for b in range(size):
            fwd, left = (size / 2 - 0.5 - a) * cell, (size / 2 - 0.5 - b) * cell
            x = x0 + fwd * math.cos(yaw) - left * math.sin(yaw)
            y = y0 + fwd * math.sin(yaw) + left * math.cos(yaw)
            near_r, near_c = range(math.floor(y / res) - p - 1, math.floor(y / res) + p + 2), \
                range(math.floor(x / res) - p - 1, math.floor(x / res) + p + 2)  # a superset of the block
            block = [(r, c) for r in near_r for c in near_c
                     if y - h < (r + 0.5) * res <= y + h and x - h < (c + 0.5) * res <= x + h]
            assert len(block) == p * p
            inside = [(r, c) for r, c in block if 0 <= r < rows and 0 <= c < cols]
            nk = sum(bool(known[r, c]) for r, c in inside)
            wall = any(known[r, c] and occupied[r, c] for r, c in inside) or len(inside) < len(block)
            m[a, b] = 1.0 if wall else 0.5 if nk else 0.0
            s[a, b] = q(sum(bool(searched[r, c]) for r, c in inside) / (p * p))
    return m, s


@pytest.mark.parametrize("cells, side", [(1.0, 1), (1.99, 1), (2.0, 2), (4.0, 4), (0.5 / 0.05, 8),
                                         (2.0 / 0.05, 32), (8.0 / 0.05, 32), (0.3 / 0.1, 2)])
def test_pool_side(cells, side):
    assert pool_side(cells) == side


@pytest.mark.parametrize("res, scales", [(0.5, (1, 4)), (0.25, (1, 2)), (0.125, (2,)), (0.0625, (4,))],
                         ids=["p1-p4", "p2-p4", "p8", "p32"])
@pytest.mark.parametrize("pose", [(11.0, 10.0, 0.0), (10.3, 9.1, 0.7), (3.0, 2.0, -2.5), (19.9, 1.2, math.pi / 2 + 1e-3)])
def test_pooled_crop_matches_the_definition(pose, res, scales):
    # Random layers on a 20 m x 22 m world; crops of 8 cells at 0.5 m x scale, some
    # reaching past the grid: point samples (p = 1) and blocks of one tile or less (2, 4),
    # of 2 x 2 tiles (8) and of up to 5 x 5 tiles (32, a 2 m cell over 0.0625 m cells).
    w = world(round(20 / res), round(22 / res), res)
    rng = np.random.default_rng(3)
    known = rng.random(w.grid.shape) < 0.6
    occupied = known & (rng.random(w.grid.shape) < 0.05 * res)
    searched = rng.random(w.grid.shape) < 0.4
    sim = BatchSim([w], SimConfig(crop_size=8, crop_resolution=0.5, crop_scales=scales, crop_pooling=True,
                                  lidar_beams=4), num_envs=1)
    sim.reset()
    set_planes(sim, known, occupied, searched)
    sim.pose[0] = pose
    obs = sim.observe()
    for k, scale in enumerate(scales):
        m, s = slow_pooled_crop(known, occupied, searched, pose, 8, 0.5 * scale, res)
        assert np.array_equal(obs["map"][0, k], m.astype(np.float32))
        assert np.array_equal(obs["searched"][0, k], s.astype(np.float32))
    assert (obs["searched"][0, -1] % 1 != 0).any()  # shares, not bits
    assert {0.5, 1.0} <= set(obs["map"][0, -1].ravel().tolist())  # free and wall blocks


def test_one_pooled_block_by_hand():
    # Robot at (10, 10) m heading +x, crop of 2 cells at 2 m (scale 4 of 0.5 m): crop cell
    # (1, 1) is centred 1 m behind and 1 m right of the robot, at (9, 9) m = cell
    # coordinates (18, 18); its block is rows and columns 16..19 (centres in (16, 20]).
    w = world()
    known = np.zeros(w.grid.shape, bool)
    occupied = np.zeros(w.grid.shape, bool)
    searched = np.zeros(w.grid.shape, bool)
    known[16:19, 16:20] = True  # 12 of 16 known, none occupied: free
    searched[16, 16:19] = True  # 3 of 16 searched: 0.1875 -> 0.19 (steps of 1 / 200: 37.5 -> 38)
    occupied[19, 18] = True  # not known (row 19): not a wall
    searched[15, 16] = True  # outside the block
    sim = BatchSim([w], SimConfig(crop_size=2, crop_resolution=2.0, crop_pooling=True, lidar_beams=4), num_envs=1)
    sim.reset()
    set_planes(sim, known, occupied, searched)
    sim.pose[0] = (10.0, 10.0, 0.0)
    obs = sim.observe()
    assert obs["map"][0, 0, 1, 1] == 0.5
    assert obs["searched"][0, 0, 1, 1] == np.float32(38 / 200)
    known[19, 18] = True  # now a known wall cell in the block
    set_planes(sim, known, occupied, searched)
    assert sim.observe()["map"][0, 0, 1, 1] == 1.0
    known[:] = False
    known[15, 15:20] = True  # next to the block, not in it
    set_planes(sim, known, occupied, searched)
    assert sim.observe()["map"][0, 0, 1, 1] == 0.0
    known[17, 16] = True  # one known cell of 16, as where a single LiDAR ray crossed: free
    set_planes(sim, known, occupied, searched)
    assert sim.observe()["map"][0, 0, 1, 1] == 0.5


def test_pooling_leaves_point_sampled_cells_alone():
    # On 0.5 m cells the 0.5 m crop (p = 1) reads one cell with or without pooling.
    w = world()
    rng = np.random.default_rng(5)
    known = rng.random(w.grid.shape) < 0.6
    layers = (known, known & (rng.random(w.grid.shape) < 0.1), rng.random(w.grid.shape) < 0.4)
    crops = []
    for pooled in (False, True):
        sim = BatchSim([w], SimConfig(crop_size=16, crop_scales=(1, 4), crop_pooling=pooled, lidar_beams=4),
                       num_envs=1)
        sim.reset()
        set_planes(sim, *layers)
        sim.pose[0] = (10.2, 9.7, 0.4)
        crops.append({k: v.copy() for k, v in sim.observe().items()})
    for key in ("map", "searched"):
        assert np.array_equal(crops[0][key][:, 0], crops[1][key][:, 0])
        assert not np.array_equal(crops[0][key][:, 1], crops[1][key][:, 1])


def test_a_thin_wall_shows_in_every_pooled_cell_it_crosses():
    # A known wall one cell (0.5 m) thick along x = 10 m, 6 m behind the robot:
    # point samples at 2 m see it in the crop row that happens to fall on it, or none;
    # 4 x 4 blocks see it in every cell of the row the wall crosses.
    w = world(60, 60)
    known = np.ones(w.grid.shape, bool)
    occupied = np.zeros(w.grid.shape, bool)
    occupied[:, 20] = True
    for pooled, walls in ((False, 0), (True, 8)):
        sim = BatchSim([w], SimConfig(crop_size=8, crop_resolution=2.0, crop_pooling=pooled, lidar_beams=4),
                       num_envs=1)
        sim.reset()
        set_planes(sim, known, occupied, np.zeros_like(known))
        sim.pose[0] = (16.1, 15.0, 0.0)  # samples at x = 9.1 + 2 k m: 9.1 and 11.1 miss [10, 10.5)
        crop = sim.observe()["map"][0, 0]
        assert (crop == 1.0).sum() == walls
