"""``toolkit.frontier.costmap``: clearances against their definition, the inflation
costs by hand, the lethal test at doorways, and the follower's point test."""

import math

import numpy as np
import pytest

from tests.frontier.maps import clear_of, env_graph, env_maps, map_view, robot_planes, slow_clear
from toolkit.frontier.constants import Q_STEPS
from toolkit.frontier.costmap import (cost_table, point_clear, reset_clearance, stamp_grid, stamp_new_obstacles,
                                      stamp_offsets)
from toolkit.sim.constants import MAP_FREE, MAP_OCCUPIED, MAP_UNKNOWN

F, O, U = MAP_FREE, MAP_OCCUPIED, MAP_UNKNOWN


def test_stamp_offsets_by_hand():
    # cap 1 cell: the cell itself (0), its side neighbours (their squares 0.5 away) and
    # diagonal ones (hypot(0.5, 0.5) = 0.707); (0, 2) is 1.5 away.
    dr, dc, d = stamp_offsets(1.0)
    got = {(int(a), int(b)): float(x) for a, b, x in zip(dr, dc, d)}
    assert len(got) == 9 and got[(0, 0)] == 0.0
    assert got[(0, 1)] == got[(-1, 0)] == 0.5
    assert got[(1, 1)] == pytest.approx(math.sqrt(0.5))
    # cap 1.6: (0, 2) at 1.5 comes in, (1, 2) at hypot(0.5, 1.5) = 1.58 too, (2, 2) at
    # 2.12 does not: 9 + 4 + 8 = 21.
    assert len(stamp_offsets(1.6)[0]) == 21


def test_edge_distances():
    clear = np.zeros(12, np.float32)
    reset_clearance(clear, 3, 4, 9.0)
    # min(r, c, 2 - r, 3 - c) + 1/2: row 1 keeps 1.5 in its two middle cells
    assert clear.reshape(3, 4).tolist() == [[0.5] * 4, [0.5, 1.5, 1.5, 0.5], [0.5] * 4]
    reset_clearance(clear, 3, 4, 1.0)  # capped
    assert clear.max() == 1.0


@pytest.mark.parametrize("cap", [1.0, 2.5, 7.4])
def test_stamped_clearance_matches_its_definition(cap):
    rng = np.random.default_rng(int(cap * 10))
    obstacles = rng.random((14, 17)) < 0.06
    assert np.allclose(clear_of(obstacles, cap), slow_clear(obstacles, cap), atol=1e-6)
    # the ground truth's clearance stamps only wall surfaces, with the same result
    grid = obstacles.astype(np.uint8)
    grid[5:9, 6:12] = 1  # a block with an inside that is never nearest
    clear = np.zeros(grid.size, np.float32)
    dr, dc, d = stamp_offsets(cap)
    stamp_grid(grid.ravel(), 0, 14, 17, clear, cap, dr, dc, d)
    assert np.allclose(clear, slow_clear(grid.astype(bool), cap), atol=1e-6)


def test_new_obstacles_are_stamped_once_and_mark_their_blocks():
    codes = np.full((16, 16), F, np.uint8)
    em = env_maps(16, 16, 4)
    clear = em.clear[0]
    reset_clearance(clear, 16, 16, 3.0)
    dr, dc, d = stamp_offsets(3.0)
    codes[9, 2] = O  # one obstacle in block (2, 0) of 4 x 4 blocks
    known, occ = robot_planes(codes)
    m = map_view(known, occ, np.zeros_like(known), clear, 16, 16)
    g = env_graph(em, 16, 16, 4)
    assert stamp_new_obstacles(m, g, em, 0, dr, dc, d, 3) == 1
    assert clear[9 * 16 + 2] == 0 and clear[9 * 16 + 4] == pytest.approx(1.5)
    # blocks within 3 cells of (9, 2): rows 6..12 -> block rows 1..3, cols 0..5 -> 0..1
    assert sorted(em.dirty_list[0, :em.dirty_n[0]].tolist()) == [4, 5, 8, 9, 12, 13]
    assert stamp_new_obstacles(m, g, em, 0, dr, dc, d, 3) == 0
    # at k = 1 there are no blocks to mark: the clearance alone changes (a fresh env's
    # maps have seen neither obstacle)
    codes[3, 12] = O
    known, occ = robot_planes(codes)
    em1 = env_maps(16, 16, 1)
    assert stamp_new_obstacles(m._replace(known=known, occ=occ), env_graph(em1, 16, 16, 1), em1, 0, dr, dc, d, 3) == 2
    assert clear[3 * 16 + 12] == 0 and em1.dirty_n[0] == 0 and not em1.dirty.any()


def test_inflation_costs_by_hand():
    # 0.05 m cells, lethal 0.37 m = 7.4 cells, inflation radius 1 m = 20 cells, factor
    # 3 / m. Bin j holds clearances [j, j + 1) / 16 cells and takes its lower edge.
    table = cost_table(7.4, 20.0, 3.0, 0.05)
    assert len(table) == 20 * Q_STEPS + 1
    assert table[int(7.3 * Q_STEPS)] == 100  # lethal: never entered, 100 at most
    # bin 150: 9.375 cells, 1.975 cells = 0.09875 m past lethal: 100 exp(-0.29625) = 74.4
    assert table[150] == 74
    # bin 300: 18.75 cells, 0.5675 m past: 100 exp(-1.7025) = 18.2
    assert table[300] == 18
    assert table[20 * Q_STEPS] == 0  # the inflation radius and beyond


def test_a_retried_plans_costs_make_the_margin_dear():
    # The footprint plan: lethal 0.35 m = 7 cells, the planners' margin 7.4 cells, cap 20.
    # Between them the narrow cost Q_NARROW; from the margin on the same inflation as a
    # plan at lethal 7.4 (its table), so paths off the narrow cells are unchanged.
    from toolkit.frontier.costmap import Q_NARROW

    foot = cost_table(7.0, 20.0, 3.0, 0.05, 7.4)
    plain = cost_table(7.4, 20.0, 3.0, 0.05)
    assert len(foot) == len(plain) == 20 * Q_STEPS + 1
    assert foot[int(7.0 * Q_STEPS)] == Q_NARROW == 200 and foot[int(7.39 * Q_STEPS)] == Q_NARROW
    assert np.array_equal(foot[int(7.4 * Q_STEPS) + 1:], plain[int(7.4 * Q_STEPS) + 1:])
    assert foot[150] == 74 and foot[20 * Q_STEPS] == 0
    assert np.array_equal(cost_table(7.4, 20.0, 3.0, 0.05, 7.4), plain)  # no band: the plain table


@pytest.mark.parametrize("res, width_m, passable", [
    (0.05, 0.75, True), (0.05, 0.70, False), (0.05, 0.80, True),
    (0.1, 0.9, True), (0.1, 0.8, False),  # 8 cells: no centre keeps 0.37 m from both jambs
    (0.5, 1.5, True), (0.5, 1.0, False),
])
def test_doorways_narrow_as_the_robot_plus_clearance_stay_open(res, width_m, passable):
    # A wall across a 4 m wide grid with one doorway; lethal = 0.35 + 0.02 m. A door of
    # n cells has cell centres (j + 1/2) cells from its left jamb: the best keeps
    # min(j + 1/2, n - j - 1/2) cells, i.e. n / 2 (n odd) or (n - 1) / 2 (n even).
    n = int(round(width_m / res))
    rows, cols = int(round(6.0 / res)) + 1, int(round(6.0 / res))  # the edges 3 m away
    obstacles = np.zeros((rows, cols), bool)
    wall = rows // 2
    obstacles[wall, :] = True
    g0 = (cols - n) // 2
    obstacles[wall, g0:g0 + n] = False
    clear = clear_of(obstacles, 1.0 / res).reshape(rows, cols)
    best = clear[wall, g0:g0 + n].max()
    assert best == pytest.approx(n / 2 if n % 2 else n / 2 - 0.5)
    assert (best >= 0.37 / res) == passable


def test_point_clear_matches_brute_force_with_suspects():
    # 0.1 m cells. Known walls, unknown gaps: an unknown cell beside a known-occupied
    # one counts as an obstacle for the follower (``suspects``).
    rng = np.random.default_rng(3)
    codes = rng.choice([U, F, O], size=(20, 24), p=[0.25, 0.68, 0.07]).astype(np.uint8)
    known, occ = robot_planes(codes)
    clear = clear_of(codes == O, 6.0)
    res = 0.1
    m = map_view(known, occ, np.zeros_like(known), clear, 20, 24, res=res)

    def slow(px, py, need, suspects):
        gx, gy = px / res, py / res
        for r in range(-2, 22):
            for c in range(-2, 26):
                inside = 0 <= r < 20 and 0 <= c < 24
                if inside:
                    blocked = codes[r, c] == O
                    if suspects and codes[r, c] == U:
                        nb = codes[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
                        blocked = (nb == O).any()
                else:
                    blocked = True
                if blocked:
                    nx = max(c - gx, 0.0, gx - (c + 1))
                    ny = max(r - gy, 0.0, gy - (r + 1))
                    if nx * nx + ny * ny < (need / res) ** 2:
                        return False
        return True

    for _ in range(300):
        px, py = rng.uniform(0, 2.4), rng.uniform(0, 2.0)
        for need in (0.1, 0.25, 0.4):
            for suspects in (False, True):
                got = point_clear(m, px, py, need, suspects)
                assert got == slow(px, py, need, suspects), (px, py, need, suspects)
