"""Planner bugs found in evaluation runs, each pinned by a test."""

import numpy as np
import pytest

from tests.frontier.maps import FOOT3_DC, FOOT3_DR, buffers, robot_planes
from toolkit.frontier.grid import ROBOT_MAP, dijkstra, traversable_map


def test_traversable_start_does_not_step_next_to_a_wall():
    # Regression (tunnel_circuit_practice_01, map frontier): from a traversable start the
    # search also took the start's relaxation step into a known-free cell beside a wall
    # corner, and the robot clipped the corner. Wall block rows 0..3, cols 0..3; start
    # (5, 4) is traversable (no wall in its 3x3); its side neighbour (4, 4) is known-free
    # but not traversable (wall (3, 3) is diagonal to it).
    codes = np.ones((10, 10), np.uint8)
    codes[0:4, 0:4] = 2
    known, occ = robot_planes(codes)
    dr, dc = FOOT3_DR, FOOT3_DC
    n = 100
    trav = np.zeros(n, bool)
    traversable_map(ROBOT_MAP, np.zeros(n, np.uint8), 0, 10, 10, known, occ, dr, dc, trav)
    assert trav[5 * 10 + 4] and not trav[4 * 10 + 4]
    bufs = buffers(n)
    settled = dijkstra(ROBOT_MAP, np.zeros(n, np.uint8), 0, 10, 10, known, occ, 5, 4, trav, *bufs, 1)
    reached = set(bufs[2][:settled].tolist())
    assert all(trav[k] for k in reached)  # only traversable cells, the start included
    assert 4 * 10 + 4 not in reached


def test_path_following_does_not_cut_a_wall_corner():
    # Regression (tunnel_circuit_practice_01, map frontier): the lookahead target was the
    # first path point 1 m away, and the straight line to it cut a wall corner.
    # Wall block rows 0..4, cols 0..4: traversable cells are those with r >= 6 or c >= 6.
    # Robot at (gx, gy) = (6.6, 5.2) facing +y; the path climbs to row 7 and turns left.
    from toolkit.frontier.control import follow

    codes = np.ones((12, 12), np.uint8)
    codes[0:5, 0:5] = 2
    known, occ = robot_planes(codes)
    dr, dc = FOOT3_DR, FOOT3_DC
    path = np.array([r * 12 + c for r, c in [(5, 6), (6, 6), (7, 6), (7, 5), (7, 4), (7, 3), (7, 2)]], np.int64)
    v, w, pos = follow(6.6 * 0.5, 5.2 * 0.5, np.pi / 2, path, len(path), 0, 12, 0.5, 0.0, 0.0, 2.0, 0.6, 0.6, 1.25,
                       0.5, ROBOT_MAP, np.zeros(144, np.uint8), 0, 12, known, occ, dr, dc)
    # Cells within one cell of the block (r <= 5 and c <= 5) are not traversable. Within
    # 2 m, the straight line to (7, 5), centre (5.5, 7.5), stays in traversable cells
    # ((5, 6), (6, 6), (6, 5), (7, 5)); the lines to (7, 4) and (7, 3) cross (5, 5) beside
    # the corner. So the target is (7, 5), at heading atan2(2.3, -1.1); the robot faces
    # pi/2 and w = error / dt.
    from toolkit.frontier.control import segment_clear

    gt = np.zeros(144, np.uint8)
    assert segment_clear(ROBOT_MAP, gt, 0, 12, 12, known, occ, dr, dc, 6.6, 5.2, 5.5, 7.5)
    assert not segment_clear(ROBOT_MAP, gt, 0, 12, 12, known, occ, dr, dc, 6.6, 5.2, 4.5, 7.5)
    err = np.arctan2(2.3, -1.1) - np.pi / 2
    # 0.45 rad off, under the 0.6 rad turn threshold: drive at v_max cos(error)
    assert pos == 0 and v == pytest.approx(0.6 * np.cos(err))
    assert w == pytest.approx(err / 0.5)
