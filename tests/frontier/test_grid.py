"""``toolkit.frontier.grid``: traversable cells and Dial's Dijkstra, against hand-made
maps and a slow plain-Python Dijkstra written from the module's definitions."""

import heapq

import numpy as np
import pytest

from tests.frontier.maps import F, FOOT1_DC, FOOT1_DR, FOOT3_DC, FOOT3_DR, O, U, buffers, robot_planes
from toolkit.frontier.grid import DIAG, GROUND_TRUTH, ORTH, ROBOT_MAP, dijkstra, traversable, traversable_map
from toolkit.worldgen.world import disc_footprint

# Robot map, row 0 first. Unknown pocket at (3..4, 5..6), one known wall at (2, 1).
#        c: 0  1  2  3  4  5  6
HAND = [[F, F, F, F, F, F, F],  # r0
        [F, F, F, F, F, F, F],  # r1
        [F, O, F, F, F, F, F],  # r2
        [F, F, F, F, F, U, U],  # r3
        [F, F, F, F, F, U, U],  # r4
        [F, F, F, F, F, F, F]]  # r5

# Traversable = inside rows 1..4 and cols 1..5 (the 3 x 3 footprint must lie in the
# grid), known free, and no *known-occupied* cell in the 3 x 3 around it (unknown
# neighbours do not block):
# - the wall (2, 1) blocks rows 1..3 x cols 0..2, so (1,1) (1,2) (2,2) (3,1) (3,2) are out
#   and (2, 1) is the wall itself; (4, 1) and (4, 2) keep clear of it (rows 3..5);
# - (3, 5) and (4, 5) are unknown, so not traversable; (3, 4), (2, 5) border the pocket
#   and stay traversable;
# - rows 0 and 5, cols 0 and 6 touch the edge.
HAND_TRAV = np.array([
    [0, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, 1, 1, 1, 0],
    [0, 0, 0, 1, 1, 1, 0],
    [0, 0, 0, 1, 1, 0, 0],
    [0, 1, 1, 1, 1, 0, 0],
    [0, 0, 0, 0, 0, 0, 0]], bool)


def trav_of(mode, grid, codes, foot_dr=FOOT3_DR, foot_dc=FOOT3_DC):
    grid = np.asarray(grid, np.uint8)
    known, occ = robot_planes(codes)
    rows, cols = grid.shape
    flat = grid.ravel().copy()
    cells = np.array([[traversable(mode, flat, 0, rows, cols, known, occ, r, c, foot_dr, foot_dc)
                       for c in range(cols)] for r in range(rows)], bool)
    out = np.zeros(rows * cols, bool)
    traversable_map(mode, flat, 0, rows, cols, known, occ, foot_dr, foot_dc, out)
    assert np.array_equal(out.reshape(rows, cols), cells)  # the map is the per-cell test
    return cells


def test_footprint_at_half_metre_cells_is_the_3x3_neighbourhood():
    # radius 0.45 m = 0.9 cells, k = 1; the diagonal square's nearest point is
    # 0.5 * hypot(0.5, 0.5) = 0.354 m < 0.45 m away, so all 9 squares overlap.
    assert np.array_equal(disc_footprint(0.35 + 0.1, 0.5), np.ones((3, 3), bool))


def test_traversable_on_the_robot_map_by_hand():
    # The ground truth passed in is all walls: robot-map mode must not look at it.
    trav = trav_of(ROBOT_MAP, np.ones((6, 7)), HAND)
    assert np.array_equal(trav, HAND_TRAV)
    for cell in [(1, 2), (2, 2), (3, 2), (1, 1), (3, 1)]:  # next to the known wall
        assert not trav[cell]
    assert not trav[3, 5] and not trav[4, 5]  # unknown
    assert not trav[0].any() and not trav[-1].any() and not trav[:, 0].any() and not trav[:, -1].any()


def test_traversable_on_the_ground_truth_ignores_the_robot_map():
    # Ground truth: one wall at (1, 4) in a 5 x 6 grid; the robot map is all unknown.
    # Traversable: rows 1..3, cols 1..4, free and no wall in the 3 x 3: the wall rules
    # out rows 0..2 x cols 3..5, leaving (1,1) (1,2) (2,1) (2,2) (3,1..4).
    grid = np.zeros((5, 6), np.uint8)
    grid[1, 4] = 1
    trav = trav_of(GROUND_TRUTH, grid, np.full((5, 6), U))
    expected = np.zeros((5, 6), bool)
    expected[1, 1:3] = expected[2, 1:3] = True
    expected[3, 1:5] = True
    assert np.array_equal(trav, expected)
    # the same with a robot map that claims walls everywhere: still the ground truth
    assert np.array_equal(trav_of(GROUND_TRUTH, grid, np.full((5, 6), O)), expected)


def slow_trav(mode, grid, codes, foot):
    """Plain-Python traversable map from the module doc."""
    rows, cols = grid.shape
    out = np.zeros((rows, cols), bool)
    for r in range(rows):
        for c in range(cols):
            ok = grid[r, c] == 0 if mode == GROUND_TRUTH else codes[r, c] == F
            for dr, dc in foot:
                rr, cc = r + dr, c + dc
                if not (0 <= rr < rows and 0 <= cc < cols):
                    ok = False
                elif mode == GROUND_TRUTH and grid[rr, cc] != 0 or mode == ROBOT_MAP and codes[rr, cc] == O:
                    ok = False
            out[r, c] = ok
    return out


def slow_dijkstra(mode, grid, codes, trav, start):
    """Plain heapq Dijkstra over the 8-connected moves the module doc allows: into a
    traversable cell, a diagonal only when both side cells are traversable, and from a
    start that is not traversable itself also into any side neighbour that is free
    (known free on the robot map)."""
    rows, cols = trav.shape
    dist = {start: 0}
    heap = [(0, start)]
    done = set()
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) in done:
            continue
        done.add((r, c))
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if not (0 <= rr < rows and 0 <= cc < cols):
                    continue
                diagonal = dr != 0 and dc != 0
                if (r, c) == start and not diagonal and not trav[start]:
                    ok = grid[rr, cc] == 0 if mode == GROUND_TRUTH else codes[rr, cc] == F
                else:
                    ok = trav[rr, cc] and (not diagonal or (trav[r, cc] and trav[rr, c]))
                if ok:
                    nd = d + (141 if diagonal else 100)
                    if nd < dist.get((rr, cc), 1 << 60):
                        dist[(rr, cc)] = nd
                        heapq.heappush(heap, (nd, (rr, cc)))
    return dist


def run_dijkstra(mode, grid, codes, start, foot_dr=FOOT3_DR, foot_dc=FOOT3_DC, bufs=None, stamp=1):
    grid = np.asarray(grid, np.uint8)
    codes = np.asarray(codes, np.uint8)
    rows, cols = grid.shape
    known, occ = robot_planes(codes)
    flat = grid.ravel().copy()
    trav = np.zeros(rows * cols, bool)
    traversable_map(mode, flat, 0, rows, cols, known, occ, foot_dr, foot_dc, trav)
    dist, parent, order, seen, done, nxt, prv = bufs if bufs is not None else buffers(rows * cols)
    n = dijkstra(mode, flat, 0, rows, cols, known, occ, start[0], start[1], trav, dist, parent, order,
                 seen, done, nxt, prv, stamp)
    settled = order[:n].copy()
    got = {(int(k) // cols, int(k) % cols): int(dist[k]) for k in settled}
    # Every settled cell is seen and done under this stamp, exactly once.
    assert len(got) == n
    assert (seen[settled] == stamp).all() and (done[settled] == stamp).all()
    return got, settled, dist, parent, trav.reshape(rows, cols)


def test_edge_costs_are_hundredths_of_a_cell():
    assert (ORTH, DIAG) == (100, 141)


def test_open_space_uses_diagonals():
    # 3 x 3 free grid, point robot at (0, 0): (1,1) 141, (1,2) = 141 + 100 = 241,
    # (2,2) = 2 * 141 = 282, (0,2) = 200.
    got, *_ = run_dijkstra(GROUND_TRUTH, np.zeros((3, 3)), np.full((3, 3), U), (0, 0), FOOT1_DR, FOOT1_DC)
    assert got == {(0, 0): 0, (0, 1): 100, (1, 0): 100, (1, 1): 141, (0, 2): 200, (2, 0): 200,
                   (1, 2): 241, (2, 1): 241, (2, 2): 282}


def test_no_corner_cutting():
    # Same grid with a wall in the middle: every diagonal move touches (1, 1) as a side
    # cell, so all paths go around on axis steps: (2,2) is 400, not 100 + 141 + 100.
    grid = np.zeros((3, 3), np.uint8)
    grid[1, 1] = 1
    got, *_ = run_dijkstra(GROUND_TRUTH, grid, np.full((3, 3), U), (0, 0), FOOT1_DR, FOOT1_DC)
    assert got == {(0, 0): 0, (0, 1): 100, (1, 0): 100, (0, 2): 200, (2, 0): 200,
                   (1, 2): 300, (2, 1): 300, (2, 2): 400}


# Start-cell relaxation. Robot map, row 0 first, 3 x 3 footprint; the robot stands at
# S = (1, 3) right above a wall it has just seen (row 0), with an unknown cell above it.
#          c: 0  1  2  3  4  5  6
RELAX = [[O, O, O, O, O, O, O],  # r0
         [F, F, F, F, F, F, F],  # r1   S = (1, 3)
         [F, F, F, U, F, F, F],  # r2
         [F, F, F, F, F, F, F],  # r3
         [F, F, F, F, F, F, F],  # r4
         [F, F, F, F, F, F, F]]  # r5


def test_start_next_to_a_wall_steps_out_through_known_free_side_cells():
    got, _, _, parent, trav = run_dijkstra(ROBOT_MAP, np.zeros((6, 7)), RELAX, (1, 3))
    # Row 1 is not traversable (the wall is in every row-1 footprint); row 2 is, except
    # the unknown (2, 3). From S: up is unknown, down is the wall, the diagonals need
    # the side cells (1, 2) / (1, 4), which are not traversable. Without the relaxation
    # S would settle alone. With it, S enters its known-free side cells (1, 2), (1, 4)
    # at 100 and goes on from there into traversable cells only:
    assert not trav[1].any() and trav[2, 2] and not trav[2, 3]
    assert got[(1, 2)] == got[(1, 4)] == 100
    assert got[(2, 2)] == got[(2, 4)] == 200  # (1, 2) -> (2, 2), not 141 from S
    assert got[(2, 1)] == 300  # (2, 2) -> (2, 1); (1, 2) -> (2, 1) would cut past (1, 1)
    assert got[(3, 1)] == 341  # (2, 2) -> (3, 1) diagonally: sides (3, 2), (2, 1) traversable
    assert got[(3, 2)] == 300 and got[(3, 3)] == 400  # (2, 2) -> (3, 3) would cut past (2, 3)
    # the relaxation is only for the start's side cells: (1, 1) stays out
    assert (1, 1) not in got and (1, 5) not in got and (2, 3) not in got
    assert parent[2 * 7 + 2] == 1 * 7 + 2 and parent[1 * 7 + 3] == -1


def test_a_traversable_start_enters_only_traversable_cells():
    # Same wall row 0, robot one row higher at (2, 3), which is traversable (its 3 x 3,
    # rows 1..3, holds no wall; (2, 3) made known free here). Its side cells (2, 2),
    # (2, 4) are traversable too, but (1, 3) below, known free and next to the wall, is
    # not: from a traversable start the search must not step there.
    codes = [list(row) for row in RELAX]
    codes[2][3] = F
    got, _, _, _, trav = run_dijkstra(ROBOT_MAP, np.zeros((6, 7)), codes, (2, 3))
    assert trav[2, 3] and not trav[1, 3]
    assert got[(2, 2)] == got[(2, 4)] == got[(3, 3)] == 100 and got[(3, 2)] == 141
    assert not any(r == 1 for r, _ in got)  # row 1 (next to the wall) is never entered


def test_start_relaxation_skips_unknown_and_occupied_side_cells():
    # 3 x 3 footprint, robot at (1, 1) of a 3 x 3 known map with (1, 2) unknown and
    # (1, 0), (0, 1), (2, 1) known walls: nothing else is traversable and no side cell
    # is known free, so only the start settles.
    codes = [[F, O, F], [O, F, U], [F, O, F]]
    got, settled, *_ = run_dijkstra(ROBOT_MAP, np.zeros((3, 3)), codes, (1, 1))
    assert got == {(1, 1): 0} and len(settled) == 1


def random_case(rng, rows, cols):
    codes = rng.choice([U, F, O], size=(rows, cols), p=[0.15, 0.75, 0.1]).astype(np.uint8)
    grid = (rng.random((rows, cols)) < 0.12).astype(np.uint8)
    return codes, grid


@pytest.mark.parametrize("mode", [ROBOT_MAP, GROUND_TRUTH])
@pytest.mark.parametrize("foot", ["1", "3"])
def test_dijkstra_matches_a_slow_reference_on_random_maps(mode, foot):
    rng = np.random.default_rng(17 + mode + 2 * int(foot))
    foot_dr, foot_dc = (FOOT1_DR, FOOT1_DC) if foot == "1" else (FOOT3_DR, FOOT3_DC)
    shape = (9, 11)
    bufs = buffers(shape[0] * shape[1])  # reused, never cleared: the stamps must do it
    stamp = 0
    big = 0
    for case in range(40):
        codes, grid = random_case(rng, *shape)
        trav_ref = slow_trav(mode, grid, codes, list(zip(foot_dr, foot_dc)))
        free = grid == 0 if mode == GROUND_TRUTH else codes == F
        candidates = np.argwhere(free)
        start = tuple(int(v) for v in candidates[rng.integers(len(candidates))])
        stamp += 1
        got, settled, dist, parent, trav = run_dijkstra(mode, grid, codes, start, foot_dr, foot_dc, bufs, stamp)
        assert np.array_equal(trav, trav_ref)
        expected = slow_dijkstra(mode, grid, codes, trav_ref, start)
        assert got == expected, f"case {case}"
        d = dist[settled]
        assert settled[0] == start[0] * shape[1] + start[1] and d[0] == 0
        assert (np.diff(d) >= 0).all()  # ``order`` lists cells by distance
        # parents: an 8-neighbour one step cheaper
        cols = shape[1]
        for k in settled[1:]:
            p = parent[k]
            dr, dc = abs(k // cols - p // cols), abs(k % cols - p % cols)
            assert max(dr, dc) == 1
            assert dist[k] - dist[p] == (DIAG if dr and dc else ORTH)
        big += len(got) > 20
    assert big >= 10  # the random maps are not all trivial
