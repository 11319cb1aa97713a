"""``toolkit.frontier.candidates``: disc utilities against brute-force counts, the
frontier tests by hand, and the choice by f = alpha d + (1 - alpha)(1 - u) on hand-made
corridors whose every number is worked out in the comments."""

import math

import numpy as np
import pytest

from tests.frontier.maps import F, O, U, buffers, map_view, plan_graph, robot_planes, set_bits
from toolkit.frontier.blocks import candidate_plane, grid_valid, is_candidate, label_cells
from toolkit.frontier.candidates import choose, disc_count, disc_half_widths, far_utilities, utility_prefix
from toolkit.frontier.constants import CAMERA, MAP
from toolkit.frontier.search import graph_dijkstra
from toolkit.frontier.state import Choice
from toolkit.sim.bits import plane_words, unpack_plane


def brute_disc(radius):
    """Offsets (dy, dx) with dx² + dy² <= R²."""
    k = int(math.floor(radius))
    return [(dy, dx) for dy in range(-k, k + 1) for dx in range(-k, k + 1) if dx * dx + dy * dy <= radius * radius]


@pytest.mark.parametrize("radius, expected", [
    (1.0, [0, 1, 0]),  # the plus: 5 cells
    (1.5, [1, 1, 1]),  # 3 x 3 (corner 2 <= 2.25)
    (math.sqrt(2.0), [1, 1, 1]),  # corner on the circle; sqrt(2)² rounds just above 2
    (2.5, [1, 2, 2, 2, 1]),  # dy = 1: sqrt(5.25) = 2.29; dy = 2: sqrt(2.25) = 1.5
    (10.0, None),  # 5 m at 0.5 m, the paper's camera range
])
def test_disc_half_widths_match_a_brute_force_disc(radius, expected):
    hw = disc_half_widths(radius)
    k = len(hw) // 2
    brute = brute_disc(radius)
    for j, h in enumerate(hw):
        assert h == max(abs(dx) for dy, dx in brute if dy == j - k)
    assert 2 * int(hw.sum()) + len(hw) == len(brute)
    if expected is not None:
        assert hw.tolist() == expected
    if radius == 10.0:
        assert len(brute) == 317  # Gauss circle problem, N(10) = 317
        assert hw[k] == 10 and hw[k + 6] == 8 and hw[k + 8] == 6  # 8² + 6² = 10²


def cell_prefix(method, known, occ, searched, rows, cols, r0, r1, c0, c1):
    """``utility_prefix`` at k = 1 (counts per cell on the fly) on a robot map."""
    m = map_view(known, occ, searched, np.zeros(rows * cols, np.float32), rows, cols)
    return utility_prefix(method, m, plan_graph(rows, cols, 1), r0, r1, c0, c1)


def slow_count(indicator, r, c, radius):
    rows, cols = indicator.shape
    return sum(1 for dy, dx in brute_disc(radius)
               if 0 <= r + dy < rows and 0 <= c + dx < cols and indicator[r + dy, c + dx])


@pytest.mark.parametrize("method", [CAMERA, MAP])
@pytest.mark.parametrize("radius", [1.0, 2.5, 4.0])
def test_disc_count_matches_brute_force_everywhere_including_edges(method, radius):
    rng = np.random.default_rng(int(radius * 10) + method)
    rows, cols = 13, 17
    codes = rng.choice([U, F, O], size=(rows, cols), p=[0.3, 0.5, 0.2]).astype(np.uint8)
    searched = (codes == F) & (rng.random((rows, cols)) < 0.5)
    known, occ = robot_planes(codes)
    plane = set_bits(searched)
    if method == CAMERA:  # unsearched and not known-occupied (unknown counts)
        indicator = ~searched & (codes != O)
    else:  # unknown
        indicator = codes == U
    hw = disc_half_widths(radius)
    # whole grid as the window
    pre = cell_prefix(method, known, occ, plane, rows, cols, 0, rows, 0, cols)
    assert pre.shape == (rows, cols + 1) and (pre[:, 0] == 0).all()
    assert np.array_equal(pre[:, -1], indicator.sum(1))
    for r in range(rows):
        for c in range(cols):
            assert disc_count(pre, 0, 0, r, c, hw) == slow_count(indicator, r, c, radius), (r, c)
    # a window that holds the discs of the cells in rows 4..8, cols 5..10 (as ``choose``
    # builds it): the count must not change
    k = len(hw) // 2
    r0, r1, c0, c1 = max(4 - k, 0), min(9 + k, rows), max(5 - k, 0), min(11 + k, cols)
    pre = cell_prefix(method, known, occ, plane, rows, cols, r0, r1, c0, c1)
    for r in range(4, 9):
        for c in range(5, 11):
            assert disc_count(pre, r0, c0, r, c, hw) == slow_count(indicator, r, c, radius), (r, c)


@pytest.mark.parametrize("far_tiles", [0, 1, 3])
def test_far_utilities_count_the_tiles_about_a_candidate_as_a_slow_count(far_tiles):
    rng = np.random.default_rng(far_tiles)
    rows, cols = 29, 35  # edge tiles of 5 rows and 3 columns
    codes = rng.choice([U, F, O], size=(rows, cols), p=[0.3, 0.5, 0.2]).astype(np.uint8)
    searched = (codes == F) & (rng.random((rows, cols)) < 0.5)
    known, occ = robot_planes(codes)
    m = map_view(known, occ, set_bits(searched), np.zeros(rows * cols, np.float32), rows, cols)
    camera = ~searched & (codes != O)
    unknown = codes == U
    cells = np.arange(rows * cols, dtype=np.int64)
    got_cam, got_map = np.empty(len(cells)), np.empty(len(cells))
    far_utilities(m, cells, len(cells), far_tiles, got_cam, got_map)
    for cell in cells:
        r, c = divmod(int(cell), cols)
        # the cells of the tiles within far_tiles of (r // 8, c // 8), inside the grid
        box = (slice(max(r // 8 - far_tiles, 0) * 8, (r // 8 + far_tiles + 1) * 8),
               slice(max(c // 8 - far_tiles, 0) * 8, (c // 8 + far_tiles + 1) * 8))
        assert got_cam[cell] == camera[box].sum() / camera[box].size, (r, c)
        assert got_map[cell] == unknown[box].sum() / unknown[box].size, (r, c)
    # by hand: cell (28, 34) lies in the corner tile, 5 rows x 3 columns of cells
    corner = (slice(24, 29), slice(32, 35))
    if far_tiles == 0:
        assert got_map[-1] == unknown[corner].sum() / 15


def test_disc_count_at_a_corner_by_hand():
    # 5 x 5, all unknown, the plus (R = 1): 5 cells in the middle, 3 at a corner (2
    # outside), 4 on an edge.
    known, occ = robot_planes(np.full((5, 5), U))
    pre = cell_prefix(MAP, known, occ, set_bits(np.zeros((5, 5), bool)), 5, 5, 0, 5, 0, 5)
    hw = disc_half_widths(1.0)
    assert [disc_count(pre, 0, 0, r, c, hw) for r, c in [(2, 2), (0, 0), (4, 4), (0, 2)]] == [5, 3, 3, 4]


def test_is_candidate_by_hand():
    # Row 0 first. Robot map and searched cells (S marks searched, all known free):
    #   r0: F F F F
    #   r1: F S F U
    #   r2: F F F F
    #   r3: F F U F
    codes = np.array([[F, F, F, F], [F, F, F, U], [F, F, F, F], [F, F, U, F]], np.uint8)
    searched = np.zeros((4, 4), bool)
    searched[1, 1] = True
    known, occ = robot_planes(codes)
    s = set_bits(searched)

    def cand(method):
        return np.array([[is_candidate(method, known, occ, s, 4, 4, r, c) for c in range(4)] for r in range(4)])

    # CAMERA: on either side of the searched region's boundary: the ring around (1, 1)
    # (unsearched, a searched 8-neighbour) and (1, 1) itself (searched, an unsearched
    # 8-neighbour that is not known-occupied).
    expected = np.zeros((4, 4), bool)
    expected[0:3, 0:3] = True
    assert np.array_equal(cand(CAMERA), expected)
    # ... but not beside a known wall: with its unsearched neighbours walls, a searched
    # cell is not a candidate
    walls = np.array([[O, O, O], [O, F, O], [O, O, O]], np.uint8)
    kw, ow = robot_planes(walls)
    one = np.zeros((3, 3), bool)
    one[1, 1] = True
    assert not is_candidate(CAMERA, kw, ow, set_bits(one), 3, 3, 1, 1)
    # MAP: an unknown 4-neighbour. (1, 3)'s: (0,3) (2,3) (1,2); (3, 2)'s: (2,2) (3,1)
    # (3,3). (2, 3) and (2, 2) border both. A diagonal unknown does not count:
    # (0, 2) touches (1, 3) only diagonally.
    expected = np.zeros((4, 4), bool)
    for cell in [(0, 3), (2, 3), (1, 2), (2, 2), (3, 1), (3, 3)]:
        expected[cell] = True
    assert np.array_equal(cand(MAP), expected)
    # outside the grid is not unknown: a known 1 x 3 strip has no map frontier
    k1, o1 = robot_planes(np.full((1, 3), F))
    assert not any(is_candidate(MAP, k1, o1, set_bits(np.zeros((1, 3), bool)), 1, 3, 0, c) for c in range(3))


def plan(codes, searched, start, method, alpha, min_cost=200, black=(), black_radius=1, radius=1.5):
    """Point-robot graph search (k = 1, no inflation) then ``choose``; returns
    (waypoint (r, c) or None, stats, dist)."""
    codes = np.asarray(codes, np.uint8)
    rows, cols = codes.shape
    known, occ = robot_planes(codes)
    s = set_bits(np.asarray(searched, bool))
    m = map_view(known, occ, s, np.full(rows * cols, 9.0, np.float32), rows, cols)  # nothing lethal
    g = plan_graph(rows, cols, 1)
    label_cells(m, g.label)
    sb, order = buffers(rows * cols)
    n = graph_dijkstra(g, np.array([start[0] * cols + start[1]]), np.zeros(1, np.int64), 1, sb, order)
    hw = disc_half_widths(radius)
    stats = np.zeros(4)
    bl = np.array([r * cols + c for r, c in black] + [0], np.int64)
    choice = Choice(float(alpha), hw, float(2 * hw.sum() + len(hw)), float(min_cost), bl, len(black), black_radius,
                    np.zeros((4, plane_words(rows, cols)), np.uint64))
    wp, node = choose(method, m, g, order, n, sb.dist, choice, stats)
    assert node == wp  # at k = 1 a node is its cell
    return (None if wp < 0 else (wp // cols, wp % cols)), stats, sb.dist


# Map frontier corridor, row 0 first. Row 1 is a known-free corridor, the robot at
# (1, 0); rows 0 and 2 are known walls with unknown pockets.
#          c: 0  1  2  3  4  5  6  7  8  9 10 11 12
CORRIDOR = [[U, O, O, O, U, U, U, O, O, O, U, U, U],  # r0
            [F, F, F, F, F, F, F, F, F, F, F, F, U],  # r1
            [O, O, U, O, O, U, O, O, O, O, U, U, U]]  # r2
# A point robot walks the corridor: dist(1, c) = 100 c (rows 0 and 2 are never
# traversable). Candidates (an unknown 4-neighbour) and their utility over the 3 x 3
# disc (R = 1.5 cells, 9 cells; u = unknown cells / 9):
#   (1, 0)   dist    0: below (0, 0)            -> skipped: nearer than min_cost 200
#   (1, 2)   dist  200: (2, 2)                  u = 1/9  {(2,2)}
#   (1, 4)   dist  400: (0, 4)                  u = 3/9  {(0,4) (0,5) (2,5)}
#   (1, 5)   dist  500: (0, 5) (2, 5)           u = 4/9  {(0,4) (0,5) (0,6) (2,5)}
#   (1, 6)   dist  600: (0, 6)                  u = 3/9  {(0,5) (0,6) (2,5)}
#   (1, 10)  dist 1000: (0, 10) (2, 10)         u = 4/9  {(0,10) (0,11) (2,10) (2,11)}
#   (1, 11)  dist 1100: (1, 12)                 u = 7/9  {(0..2, 12) (0, 10..11) (2, 10..11)}
# (1,1) (1,3) (1,7..9) have only known 4-neighbours. 6 candidates, max cost 1100.
# d + (1 - u) (= 2 f at alpha 0.5):
#   (1,2)  0.1818 + 0.8889 = 1.0707     (1,4)  0.3636 + 0.6667 = 1.0303
#   (1,5)  0.4545 + 0.5556 = 1.0101 <-  (1,6)  0.5455 + 0.6667 = 1.2121
#   (1,10) 0.9091 + 0.5556 = 1.4646     (1,11) 1.0000 + 0.2222 = 1.2222
# alpha = 1: f = d -> the nearest, (1, 2); alpha = 0: f = 1 - u -> the most unknown,
# (1, 11); alpha = 0.5 -> (1, 5).
NOTHING = np.zeros((3, 13), bool)


def test_corridor_distances_by_hand():
    _, _, dist = plan(CORRIDOR, NOTHING, (1, 0), MAP, 0.5)
    assert [int(dist[13 + c]) for c in range(12)] == [100 * c for c in range(12)]


@pytest.mark.parametrize("alpha, cell, d, u", [
    (1.0, (1, 2), 200 / 1100, 1 / 9),
    (0.0, (1, 11), 1.0, 7 / 9),
    (0.5, (1, 5), 500 / 1100, 4 / 9),
])
def test_map_frontier_choice_by_alpha(alpha, cell, d, u):
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, alpha)
    assert wp == cell
    assert stats[0] == 6  # candidates
    assert stats[1] == pytest.approx(d) and stats[2] == pytest.approx(u)


def test_min_cost_skips_candidates_at_the_robot():
    # min_cost 0: the robot's own cell (1, 0) (unknown (0, 0) below it) is a candidate
    # at d = 0, the nearest: alpha = 1 takes it. 7 candidates.
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, 1.0, min_cost=0)
    assert wp == (1, 0) and stats[0] == 7 and stats[1] == 0.0
    # min_cost 201 drops (1, 2) at 200 too: the nearest left is (1, 4); 5 candidates.
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, 1.0, min_cost=201)
    assert wp == (1, 4) and stats[0] == 5


def test_blacklist_skips_candidates_near_a_blacklisted_cell():
    # Blacklist (1, 11) with radius 1 (Chebyshev): (1, 10) and (1, 11) go; 4 candidates
    # left, max cost 600. alpha = 0 -> the most unknown left, (1, 5) with 4/9, at
    # d = 500 / 600.
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, 0.0, black=[(1, 11)], black_radius=1)
    assert wp == (1, 5) and stats[0] == 4
    assert stats[1] == pytest.approx(500 / 600) and stats[2] == pytest.approx(4 / 9)
    # radius 0: only (1, 11) itself; (1, 5) and (1, 10) tie at 4/9 and the nearer
    # (settled first) wins. 5 candidates.
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, 0.0, black=[(1, 11)], black_radius=0)
    assert wp == (1, 5) and stats[0] == 5
    # blacklisting (1, 5) with radius 1 removes (1, 4) (1, 5) (1, 6): alpha = 0.5 then
    # compares (1,2) 1.0707, (1,10) 1.4646, (1,11) 1.2222 -> (1, 2); 3 candidates.
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, 0.5, black=[(1, 5)], black_radius=1)
    assert wp == (1, 2) and stats[0] == 3
    # Chebyshev, not Manhattan: a blacklisted (0, 3) at radius 1 reaches (1, 2) and (1, 4)
    wp, stats, _ = plan(CORRIDOR, NOTHING, (1, 0), MAP, 1.0, black=[(0, 3)], black_radius=1)
    assert wp == (1, 5) and stats[0] == 4


# Camera frontier corridor, row 0 first: known walls around a known-free corridor,
# except an unknown stretch below its far end; searched: (1, 0..3) and (1, 8..9).
#          c: 0  1  2  3  4  5  6  7  8  9 10 11 12
CAM_MAP = [[O, O, O, O, O, O, O, O, O, O, O, O, O],  # r0
           [F, F, F, F, F, F, F, F, F, F, F, F, F],  # r1
           [O, O, O, O, O, O, O, O, O, O, U, U, U]]  # r2
CAM_SEARCHED = np.zeros((3, 13), bool)
CAM_SEARCHED[1, 0:4] = CAM_SEARCHED[1, 8:10] = True
# Candidates (either side of the searched region's boundary) and utility (unsearched
# and not known-occupied, over the 9 cells of the 3 x 3 disc):
#   (1, 3)  dist  300: searched, (1, 4) beside it   u = 1/9 {(1,4)}
#   (1, 4)  dist  400: next to (1, 3)               u = 2/9 {(1,4) (1,5)}
#   (1, 7)  dist  700: next to (1, 8)               u = 2/9 {(1,6) (1,7)}
#   (1, 8)  dist  800: searched, (1, 7) beside it   u = 1/9 {(1,7)}
#   (1, 9)  dist  900: searched, (1, 10) beside it  u = 2/9 {(1,10) (2,10)}  (unknown counts)
#   (1, 10) dist 1000: next to (1, 9)               u = 4/9 {(1,10) (1,11) (2,10) (2,11)}
# (1, 5), (1, 6), (1, 11), (1, 12) have no searched neighbour, (1, 0..2) no unsearched
# one but walls. Max cost 1000; d + (1 - u) (= 2 f at alpha 0.5):
#   (1,3) 0.3 + 0.8889 = 1.1889   (1,4) 0.4 + 0.7778 = 1.1778 <-   (1,7) 1.4778
#   (1,8) 1.6889   (1,9) 1.6778   (1,10) 1.0 + 0.5556 = 1.5556
@pytest.mark.parametrize("alpha, cell", [(1.0, (1, 3)), (0.5, (1, 4)), (0.0, (1, 10))])
def test_camera_frontier_choice_by_alpha(alpha, cell):
    wp, stats, _ = plan(CAM_MAP, CAM_SEARCHED, (1, 0), CAMERA, alpha)
    assert wp == cell and stats[0] == 6
    u = {(1, 3): 1 / 9, (1, 4): 2 / 9, (1, 10): 4 / 9}[cell]
    assert stats[1] == pytest.approx(100 * cell[1] / 1000) and stats[2] == pytest.approx(u)


def test_alpha_trades_distance_for_utility_where_it_should():
    # (1, 10) beats (1, 4) when alpha + (1 - alpha) 5/9 < 0.4 alpha + (1 - alpha) 7/9,
    # i.e. alpha < (2/9) / (0.6 + 2/9) = 0.2703; (1, 3) beats (1, 4) when
    # 0.3 alpha + (1 - alpha) 8/9 < 0.4 alpha + (1 - alpha) 7/9, i.e. alpha > 1/1.9 = 0.5263.
    for alpha, cell in [(0.26, (1, 10)), (0.28, (1, 4)), (0.52, (1, 4)), (0.53, (1, 3))]:
        assert plan(CAM_MAP, CAM_SEARCHED, (1, 0), CAMERA, alpha)[0] == cell, alpha


def test_no_candidate_returns_minus_one():
    # everything searched: no camera frontier; everything known: no map frontier
    codes = np.full((3, 5), F, np.uint8)
    for method, searched in [(CAMERA, np.ones((3, 5), bool)), (MAP, np.zeros((3, 5), bool))]:
        wp, stats, _ = plan(codes, searched, (1, 0), method, 0.5)
        assert wp is None and stats[0] == 0


def slow_is_candidate(method, codes, searched, r, c):
    """The frontier test cell by cell, from the module doc of ``candidates``."""
    rows, cols = codes.shape
    inside = [(r + dr, c + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr or dc)
              and 0 <= r + dr < rows and 0 <= c + dc < cols]
    if method == CAMERA:
        return any(searched[n] != searched[r, c] and (not searched[r, c] or codes[n] != O) for n in inside)
    four = [n for n in inside if abs(n[0] - r) + abs(n[1] - c) == 1]
    return any(codes[n] == U and not searched[n] for n in four)


@pytest.mark.parametrize("shape", [(24, 24), (21, 19)])
def test_frontier_tests_cell_by_cell_and_by_words_match_the_slow_rule(shape):
    # Tiles searched (or known) throughout, not at all, and mixed, on grids whose sides
    # are and are not multiples of the 8-cell tile (words that reach off the grid):
    # is_candidate and the word version (candidate_plane) must agree with the
    # cell-by-cell rule everywhere.
    rng = np.random.default_rng(shape[1])
    rows, cols = shape
    for case in range(6):
        codes = rng.choice([U, F, O], size=shape, p=[0.3, 0.6, 0.1]).astype(np.uint8)
        searched = rng.random(shape) < 0.5
        for tr in range(0, rows, 8):
            for tc in range(0, cols, 8):
                kind = rng.integers(4)
                tile = (slice(tr, tr + 8), slice(tc, tc + 8))
                if kind == 0:
                    searched[tile] = True
                elif kind == 1:
                    searched[tile] = False
                elif kind == 2:
                    codes[tile] = F
        searched &= codes == F  # the camera only searches free cells
        known, occ = robot_planes(codes)
        s = set_bits(searched)
        for method in (CAMERA, MAP):
            got = np.array([[is_candidate(method, known, occ, s, rows, cols, r, c) for c in range(cols)]
                            for r in range(rows)])
            want = np.array([[slow_is_candidate(method, codes, searched, r, c) for c in range(cols)]
                             for r in range(rows)])
            assert np.array_equal(got, want), (case, method)
            assert want.any() and not want.all()
            # the same cells by whole words, in buffers of a larger grid
            words = plane_words(rows, cols)
            valid, out = np.zeros(words + 3, np.uint64), np.full(words + 3, 5, np.uint64)
            grid_valid(rows, cols, valid)
            assert unpack_plane(valid[:words], rows, cols).all()
            assert sum(bin(int(v)).count("1") for v in valid[:words]) == rows * cols  # no cell off the grid
            candidate_plane(method, known, occ, s, rows, cols, valid, np.zeros((2, words + 3), np.uint64), out)
            assert np.array_equal(unpack_plane(out[:words], rows, cols), want), (case, method)
