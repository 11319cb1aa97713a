"""``toolkit.frontier.blocks``: the planning graph's components and joins by hand, its
reachability against the fine grid's, the bit-row candidate and utility counts against
the per-cell tests, and incremental rebuilds against full ones."""

import numpy as np
import pytest
from scipy import ndimage

from tests.frontier.maps import (F, O, U, clear_of, env_graph, env_maps, map_view, plan_graph, robot_planes,
                                 set_bits)
from toolkit.frontier.blocks import (build_graph, is_candidate, label_cells, mark_knowledge, rebuild_dirty,
                                     rebuild_fronts, row_bits, traversable, update_labels, utility_cell)
from toolkit.frontier.constants import CAMERA, MAP, MAX_COMPONENTS
from toolkit.frontier.costmap import cell_cost, cost_table, stamp_new_obstacles, stamp_offsets
from toolkit.frontier.planner import reset_env
from toolkit.sim.bits import popcount, tile_index, unpack_plane


def test_row_bits_and_popcount_against_unpacked_planes():
    rng = np.random.default_rng(0)
    mask = rng.random((21, 75)) < 0.4
    plane = set_bits(mask)
    grid = unpack_plane(plane, 21, 75)
    for r in range(-1, 22):
        for c0 in (-3, -1, 0, 5, 13, 60, 70):
            for n in (1, 7, 9, 20, 62):
                x = int(row_bits(plane, r, c0, n, 21, 75, 10))
                expect = sum(1 << j for j in range(n) if 0 <= r < 21 and 0 <= c0 + j < 75 and grid[r, c0 + j])
                assert x == expect, (r, c0, n)
                assert popcount(np.uint64(x)) == bin(expect).count("1")


class Graph:
    """The planning graph of a robot map (no obstacle stamping unless ``cap``)."""

    def __init__(self, codes, k, searched=None, lethal=0.0, cap=None):
        codes = np.asarray(codes, np.uint8)
        self.rows, self.cols = rows, cols = codes.shape
        self.k = k
        self.bcols, self.brows = -(-cols // k), -(-rows // k)
        nb = self.bcols * self.brows
        self.known, self.occ = robot_planes(codes)
        self.searched = set_bits(np.zeros(codes.shape, bool) if searched is None else np.asarray(searched, bool))
        if cap is None:
            self.clear = np.full(rows * cols, 50.0, np.float32)
        else:
            self.clear = clear_of(codes == O, cap)
        self.lethal = lethal
        self.table = np.zeros(1, np.int64)  # no inflation: every cost 0
        self.m = map_view(self.known, self.occ, self.searched, self.clear, rows, cols, lethal, self.table)
        self.g = g = plan_graph(rows, cols, k)
        self.label, self.ncomp, self.ncost, self.mask_e, self.mask_n = g.label, g.ncomp, g.ncost, g.mask_e, g.mask_n
        self.cand, self.ucount = g.cand, g.ucount
        build_graph(self.m, g, np.zeros(k * k, np.int64))
        rebuild_fronts(self.m, g, np.arange(nb, dtype=np.int32), nb, np.zeros((3, k + 2), np.uint64))

    def labels(self):
        return self.label.reshape(self.rows, self.cols)

    def components(self):
        """Union-find over the nodes through the join masks: node -> root."""
        parent = {}

        def find(x):
            while parent.setdefault(x, x) != x:
                x = parent[x]
            return x

        for b in range(self.brows * self.bcols):
            for a in range(self.ncomp[b]):
                find(b * MAX_COMPONENTS + a)
            for mask, b2 in ((int(self.mask_e[b]), b + 1), (int(self.mask_n[b]), b + self.bcols)):
                for bit in range(16):
                    if mask >> bit & 1:
                        x, y = b * MAX_COMPONENTS + bit // 4, b2 * MAX_COMPONENTS + bit % 4
                        parent[find(x)] = find(y)
        return {x: find(x) for x in list(parent)}


# 6 x 6 robot map, row 0 first, blocks of k = 3: (0, 0) rows 0..2 cols 0..2, (0, 1)
# cols 3..5, (1, 0) rows 3..5 cols 0..2, (1, 1). Point robot (nothing lethal).
#          c: 0  1  2  3  4  5
HAND = [[F, F, F, F, F, F],  # r0
        [O, O, F, F, O, F],  # r1
        [F, F, F, F, O, F],  # r2
        [F, O, F, F, O, F],  # r3
        [F, O, F, F, O, F],  # r4
        [F, O, F, O, O, O]]  # r5


def test_components_and_joins_by_hand():
    g = Graph(HAND, 3)
    lab = g.labels()
    # block 0: one piece ((1, 2) joins row 0 to row 2); block 1: row 0 joins cols 3 and
    # 5; block 2: col 1 walls off col 0 (component 1, met first) from col 2 (2);
    # block 3: col 4 walls off (3..4, 3) (1) from (3..4, 5) (2).
    assert g.ncomp.tolist() == [1, 1, 2, 2]
    assert lab[3:6, 0].tolist() == [1, 1, 1] and lab[3:6, 2].tolist() == [2, 2, 2] and (lab[3:6, 1] == 0).all()
    assert lab[3:5, 3].tolist() == [1, 1] and lab[3:5, 5].tolist() == [2, 2] and (lab[5, 3:6] == 0).all()
    # joins, bit 4 a + a2 (component a here, a2 across the border):
    # block 0 east: rows 0..2 cross from (r, 2) to (r, 3): 0 -> 0.
    # block 0 north (row 2 -> row 3): (2, 0) -> block 2's component 0, (2, 2) -> its 1.
    # block 1 north: (2, 3) -> block 3's 0, (2, 5) -> its 1; (2, 4) is a wall.
    # block 2 east: (3, 2) and (4, 2) (component 1) -> (3, 3), (4, 3) (component 0).
    assert g.mask_e.tolist() == [1, 0, 1 << 4, 0]
    assert g.mask_n.tolist() == [0b11, 0b11, 0, 0]
    roots = g.components()
    assert len(set(roots.values())) == 1  # all one piece, as in the fine grid


def test_more_pieces_than_kept_are_left_out():
    # One 9 x 1 block row with k = 9: five free cells split by walls make five pieces;
    # the fifth (met last) is left out (label 0).
    g = Graph([[F, O, F, O, F, O, F, O, F]], 9)
    assert g.ncomp[0] == MAX_COMPONENTS == 4
    assert g.labels()[0].tolist() == [1, 0, 2, 0, 3, 0, 4, 0, 0]


@pytest.mark.parametrize("k", [2, 3, 5, 8])
def test_reachability_is_the_fine_grids(k):
    rng = np.random.default_rng(k)
    for case in range(12):
        codes = rng.choice([U, F, O], size=(23, 29), p=[0.1, 0.8, 0.1]).astype(np.uint8)
        g = Graph(codes, k, lethal=1.2, cap=3.0)  # lethal: cells nearer than 1.2 cells to a wall
        lab = g.labels()
        trav = lab > 0
        fine, n = ndimage.label(trav)  # 4-connected, as the planner's moves join cells
        roots = g.components()
        node = np.full(trav.shape, -1)
        for r, c in zip(*np.nonzero(trav)):
            node[r, c] = roots[((r // k) * g.bcols + c // k) * MAX_COMPONENTS + lab[r, c] - 1]
        # the same partition: each fine component maps to one graph component and back
        pairs = {(int(fine[r, c]), int(node[r, c])) for r, c in zip(*np.nonzero(trav))}
        assert len(pairs) == n == len({p[1] for p in pairs}), case


def reference_front(g):
    """Per-cell candidates (the most clear per node, first in row-major order on ties)
    and utility counts, from ``is_candidate`` and ``utility_cell``."""
    nb = g.brows * g.bcols
    cand = np.full(2 * MAX_COMPONENTS * nb, -1, np.int64)
    ucount = np.zeros(2 * nb, np.int64)
    lab = g.labels()
    tcols = (g.cols + 7) >> 3
    for r in range(g.rows):
        for c in range(g.cols):
            b = (r // g.k) * g.bcols + c // g.k
            for m in (CAMERA, MAP):
                word, bit = tile_index(r, c, tcols)
                ucount[2 * b + m] += utility_cell(m, g.known[word], g.occ[word], g.searched[word], np.uint64(bit))
                if lab[r, c] and is_candidate(m, g.known, g.occ, g.searched, g.rows, g.cols, r, c):
                    slot = 2 * (b * MAX_COMPONENTS + int(lab[r, c]) - 1) + m
                    if cand[slot] < 0 or g.clear[r * g.cols + c] > g.clear[cand[slot]]:
                        cand[slot] = r * g.cols + c
    return cand, ucount


@pytest.mark.parametrize("k", [1, 3, 4, 7, 16])
def test_bit_row_candidates_match_the_per_cell_tests(k):
    rng = np.random.default_rng(10 + k)
    for _ in range(6):
        codes = rng.choice([U, F, O], size=(37, 41), p=[0.3, 0.6, 0.1]).astype(np.uint8)
        searched = (codes == F) & (rng.random(codes.shape) < 0.5)
        g = Graph(codes, k, searched=searched, lethal=1.0, cap=4.0)
        cand, ucount = reference_front(g)
        assert np.array_equal(g.cand, cand) and np.array_equal(g.ucount, ucount)


def reveal(rng, codes, truth, searched, side):
    """One round of a robot map revealed in place: a random rectangle (sides 3 to
    ``side`` - 1) of ``codes`` takes the ``truth``; a fresh draw of 30 % of the map's
    known free cells joins ``searched``, and of 5 % of its unknown free ones (the
    camera searches cells the LiDAR has not mapped). Returns the robot's known and
    occupied planes."""
    rows, cols = codes.shape
    r0, c0 = rng.integers(0, rows - 5), rng.integers(0, cols - 5)
    h, w = rng.integers(3, side), rng.integers(3, side)
    codes[r0:r0 + h, c0:c0 + w] = truth[r0:r0 + h, c0:c0 + w]
    draw = rng.random((rows, cols))
    searched |= (codes == F) & (draw < 0.3) | (codes == U) & (truth == F) & (draw > 0.95)
    return robot_planes(codes)


def test_incremental_rebuilds_equal_full_ones():
    # A robot map revealed in rounds (rectangles becoming known, walls among them,
    # searched patches), maintained as the planner does: new obstacles stamped, changed
    # tiles' blocks rebuilt. After every round it must equal a graph built from scratch.
    rng = np.random.default_rng(5)
    rows, cols, k, cap, lethal = 45, 52, 6, 5.0, 2.0
    truth = np.where(rng.random((rows, cols)) < 0.08, O, F).astype(np.uint8)
    codes = np.full((rows, cols), U, np.uint8)
    searched = np.zeros((rows, cols), bool)
    bcols = -(-cols // k)
    dr, dc, d = stamp_offsets(cap)
    em = env_maps(rows, cols, k)
    g = env_graph(em, rows, cols, k)
    reset_env(em, 0, g, True, cap)
    # nothing known: every cell unsearched and unknown, so each block counts its cells
    for b in range(g.brows * bcols):
        br, bc = divmod(b, bcols)
        n = (min(br * k + k, rows) - br * k) * (min(bc * k + k, cols) - bc * k)
        assert g.ucount[2 * b] == g.ucount[2 * b + 1] == n
    table = cost_table(lethal, cap, 3.0, 0.1)
    for _ in range(10):
        known, occ = reveal(rng, codes, truth, searched, 15)
        m = map_view(known, occ, set_bits(searched), em.clear[0], rows, cols, lethal, table)
        stamp_new_obstacles(m, g, em, 0, dr, dc, d, int(np.ceil(cap)))
        mark_knowledge(m, g, em, 0)
        rebuild_dirty(m, g, em, 0, True, np.zeros(k * k, np.int64), np.zeros((3, k + 2), np.uint64))
        assert em.dirty_n[0] == 0 and not em.dirty.any()
        full = Graph(codes, k, searched=searched, lethal=lethal, cap=cap)
        assert np.array_equal(m.clear, full.clear)
        assert np.array_equal(g.label, full.label) and np.array_equal(g.ncomp, full.ncomp)
        assert np.array_equal(g.mask_e, full.mask_e) and np.array_equal(g.mask_n, full.mask_n)
        assert np.array_equal(g.cand, full.cand) and np.array_equal(g.ucount, full.ucount)


@pytest.mark.parametrize("shape", [(40, 37), (16, 16)])
def test_k1_labels_match_the_cell_rule_everywhere_in_a_reused_buffer(shape):
    # The robot map labels only the box of tiles it has sensed and zeroes the rest; in
    # a buffer another env's labels filled, every cell must come out as the rule says:
    # 1 + inflation cost where traversable (clear enough, known free or searched).
    rng = np.random.default_rng(shape[0])
    rows, cols = shape
    table = cost_table(0.4, 3.0, 2.0, 0.5)
    for case in range(4):
        codes = np.full(shape, U, np.uint8)
        r0, c0 = rng.integers(0, rows // 2), rng.integers(0, cols // 2)
        patch = (slice(r0, r0 + rows // 3), slice(c0, c0 + cols // 3))
        codes[patch] = rng.choice([F, O], size=codes[patch].shape, p=[0.85, 0.15])
        searched = (codes == F) & (rng.random(shape) < 0.3) if case else np.zeros(shape, bool)
        if case == 3:
            codes[:] = U  # nothing sensed
            searched[:] = False
        known, occ = robot_planes(codes)
        m = map_view(known, occ, set_bits(searched), clear_of(codes == O, 2.0), rows, cols, 0.4, table)
        label = np.full(rows * cols + 5, 7, np.uint8)  # longer, as the per-thread buffers are
        label_cells(m, label)
        want = np.array([1 + cell_cost(m.clear, r * cols + c, table) if traversable(False, m, r, c) else 0
                         for r in range(rows) for c in range(cols)], np.uint8)
        assert np.array_equal(label[:rows * cols], want), case
        assert (want > 0).any() == (case != 3)


@pytest.mark.parametrize("cap", [2.0, 2.6])
def test_k1_labels_kept_between_plans_equal_labels_built_afresh(cap):
    # At k = 1 each env keeps its labels and relabels, at a plan, the cells within the
    # inflation radius of the tiles sensed anew. The robot map is revealed in rounds
    # (rectangles, walls among them, searched patches, some beyond the mapped cells),
    # new obstacles stamped at every round as at every step, and the labels brought up
    # to date every few rounds only, as plans are: they must equal labels built from
    # scratch each time, in a first episode and in a second one on the same env.
    rng = np.random.default_rng(int(10 * cap))
    rows, cols, lethal = 43, 50, 1.2
    reach = int(np.ceil(cap))  # tables.geometry's dirty_reach
    dr, dc, d = stamp_offsets(cap)
    assert np.abs(dr).max() <= reach
    truth = np.where(rng.random((rows, cols)) < 0.08, O, F).astype(np.uint8)
    table = cost_table(lethal, cap, 3.0, 0.5)
    em = env_maps(rows, cols, 1)
    g = env_graph(em, rows, cols, 1)
    em.label[0] = 9  # a reset must clear what an earlier episode left

    def update_and_check(codes, searched, what):
        known, occ = robot_planes(codes)
        m = map_view(known, occ, set_bits(searched), em.clear[0], rows, cols, lethal, table)
        stamp_new_obstacles(m, g, em, 0, dr, dc, d, reach)
        changed = update_labels(m, g.label, em.seen_known[0], em.seen_searched[0], reach)
        assert update_labels(m, g.label, em.seen_known[0], em.seen_searched[0], reach) == 0  # nothing new
        fresh = np.full(rows * cols, 7, np.uint8)
        label_cells(m, fresh)
        assert np.array_equal(g.label, fresh), what
        return changed, fresh

    for episode in range(2):
        reset_env(em, 0, g, True, cap)
        codes = np.full((rows, cols), U, np.uint8)
        searched = np.zeros((rows, cols), bool)
        relabelled = 0
        for round_ in range(14):
            known, occ = reveal(rng, codes, truth, searched, 12)
            if round_ % 3 != 2:
                m = map_view(known, occ, set_bits(searched), em.clear[0], rows, cols, lethal, table)
                stamp_new_obstacles(m, g, em, 0, dr, dc, d, reach)
                continue
            relabelled += update_and_check(codes, searched, (episode, round_))[0]
        assert relabelled > 0 and len(set(g.label.tolist())) > 3
    # A third episode sensing at once the map the second ended with: every tile as the
    # env last saw it, so only the reset of what it saw makes it relabel them.
    reset_env(em, 0, g, True, cap)
    assert update_and_check(codes, searched, "same map")[0] > 0
    # Walls sensed alone, each in a corner of its tile, two tiles apart: at (8, 7) (its
    # tile's first row, last column) and (31, 24) (last row, first column). They change
    # the labels of cells up to ``reach`` cells into the tiles beyond the four sides,
    # which did not change.
    codes = np.full((rows, cols), F, np.uint8)
    codes[8, 7] = codes[31, 24] = U
    none = np.zeros((rows, cols), bool)
    reset_env(em, 0, g, True, cap)
    assert update_and_check(codes, none, "all free")[0] == 6 * 7  # every tile
    before = g.label.reshape(rows, cols).copy()
    codes[8, 7] = codes[31, 24] = O
    assert update_and_check(codes, none, "walls")[0] == 2
    moved = g.label.reshape(rows, cols) != before
    assert moved[8, 7 + reach] and moved[8 - reach, 7] and moved[31 + reach, 24] and moved[31, 24 - reach]
    assert not (moved[8, 8 + reach] or moved[7 - reach, 7] or moved[32 + reach, 24] or moved[31, 23 - reach])


def test_k1_oracle_labels_match_the_cell_rule_at_the_worlds_offset():
    # The oracles label every cell from the ground truth of their world, which sits at
    # an offset in the bank's concatenated grids; the robot's planes play no part.
    rng = np.random.default_rng(5)
    rows, cols = 21, 19
    table = cost_table(0.4, 3.0, 2.0, 0.5)
    truth = (rng.random((rows, cols)) < 0.2).astype(np.uint8)
    off = 37
    grids = np.concatenate([np.ones(off, np.uint8), truth.ravel(), np.ones(11, np.uint8)])
    empty = set_bits(np.zeros((rows, cols), bool))
    m = map_view(empty, empty, empty, clear_of(truth == 1, 2.0), rows, cols, 0.4, table)._replace(
        mode_gt=True, grids=grids, off=off)
    label = np.full(rows * cols, 7, np.uint8)
    label_cells(m, label)
    want = np.array([1 + cell_cost(m.clear, r * cols + c, table) if traversable(True, m, r, c) else 0
                     for r in range(rows) for c in range(cols)], np.uint8)
    assert np.array_equal(label, want)
    assert len(set(want[want > 0].tolist())) > 2 and (want[truth.ravel() == 1] == 0).all()
