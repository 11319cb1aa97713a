"""Tile planes and the boxes of touched cells that let a reset clear only those tiles."""

import numpy as np

from numba import njit

from toolkit.sim.bits import (EMPTY_BOX, box_counts, box_mask, clear_box, empty_box, pack_plane, plane_words,
                              popcount, unpack_plane, unsigned, widen_box)


def test_clear_box_clears_exactly_the_tiles_it_touches():
    rng = np.random.default_rng(0)
    for _ in range(200):
        rows, cols = (int(n) for n in rng.integers(1, 40, 2))
        plane = rng.integers(0, 2**63, plane_words(rows, cols) + 3, dtype=np.uint64)  # + words of a larger world
        before = plane.copy()
        r0, c0 = int(rng.integers(-5, rows + 5)), int(rng.integers(-5, cols + 5))
        box = np.array([r0, r0 + rng.integers(0, 20), c0, c0 + rng.integers(0, 20)], np.int64)
        clear_box(plane, box, rows, cols)
        # By hand: tile (i, j) holds rows 8i..8i+7 and columns 8j..8j+7 of the grid; it
        # is cleared when those meet the box within the grid.
        tcols = (cols + 7) // 8
        for word in range(plane.size):
            i, j = divmod(word, tcols)
            rr = set(range(8 * i, min(8 * i + 8, rows))) & set(range(max(box[0], 0), min(box[1], rows - 1) + 1))
            cc = set(range(8 * j, min(8 * j + 8, cols))) & set(range(max(box[2], 0), min(box[3], cols - 1) + 1))
            hit = word < plane_words(rows, cols) and rr and cc
            assert plane[word] == (0 if hit else before[word])


def test_empty_box_clears_nothing_and_widens_to_the_first_cells():
    plane = np.full(plane_words(16, 16), 2**64 - 1, np.uint64)
    box = np.zeros(4, np.int64)
    empty_box(box)
    assert tuple(box) == EMPTY_BOX
    clear_box(plane, box, 16, 16)
    assert unpack_plane(plane, 16, 16).all()
    widen_box(box, 9, 9, 3, 4)
    widen_box(box, 10, 12, 1, 2)
    assert box.tolist() == [9, 12, 1, 4]
    clear_box(plane, box, 16, 16)
    cells = unpack_plane(plane, 16, 16)
    assert not cells[8:16, 0:8].any() and cells[:8].all() and cells[8:, 8:].all()  # one tile: rows 8..15, cols 0..7


def test_pack_plane_is_the_inverse_of_unpack_plane():
    # 13 x 19 cells: partial tiles on both edges, whose bits beyond the grid stay clear
    grid = (np.random.default_rng(3).random((13, 19)) < 0.4).astype(np.uint8)
    plane = pack_plane(grid)
    assert plane.dtype == np.uint64 and plane.shape == (plane_words(13, 19),)
    assert np.array_equal(unpack_plane(plane, 13, 19), grid.astype(bool))
    assert np.array_equal(unpack_plane(plane, 16, 24)[13:], np.zeros((3, 24), bool))
    # cell (r, c) is bit (r % 8) * 8 + c % 8 of word (r // 8) * tcols + c // 8
    one = np.zeros((13, 19), np.uint8)
    one[9, 17] = 1
    expected = np.zeros(plane_words(13, 19), np.uint64)
    expected[1 * 3 + 2] = np.uint64(1) << np.uint64(1 * 8 + 1)
    assert np.array_equal(pack_plane(one), expected)


def test_box_mask_by_hand():
    # rows 1..2, columns 3..5 of a tile: bits 8 * r + c
    expected = sum(1 << (8 * r + c) for r in (1, 2) for c in (3, 4, 5))
    assert int(box_mask(1, 2, 3, 5)) == expected
    assert int(box_mask(0, 7, 0, 7)) == 2**64 - 1
    assert int(box_mask(7, 7, 7, 7)) == 1 << 63


def test_unsigned_wraps_negatives_with_and_without_jit():
    from numba import njit

    compiled = njit(lambda x: unsigned(x))
    for f in (unsigned, compiled):
        assert f(5) == 5 and f(-1) == 2**64 - 1 and f(-8) == 2**64 - 8


@njit(cache=True)
def _popcount_compiled(x):
    return popcount(x)


def test_popcount_with_and_without_jit():
    for x in (0, 1, 0xFF, 2**63, 2**64 - 1, 0x0101010101010101):
        assert popcount(np.uint64(x)) == _popcount_compiled(np.uint64(x)) == bin(x).count("1")


def test_box_counts_equal_numpy_counts():
    # Random layers of one env among three; boxes from a single cell to many tiles.
    rng = np.random.default_rng(1)
    rows, cols = 45, 70
    layers = [rng.random((rows, cols)) < share for share in (0.6, 0.3, 0.5)]
    n = plane_words(rows, cols)
    planes = [np.zeros((3, n), np.uint64) for _ in layers]
    for plane, cells in zip(planes, layers):
        plane[1] = pack_plane(cells)
        plane[0] = plane[2] = ~np.uint64(0)  # the other envs' words must not count
    known, occ, searched = layers
    for _ in range(300):
        r0, c0 = int(rng.integers(0, rows)), int(rng.integers(0, cols))
        r1, c1 = int(rng.integers(r0, rows)), int(rng.integers(c0, cols))
        box = (slice(r0, r1 + 1), slice(c0, c1 + 1))
        want = (known[box].sum(), (known & occ)[box].sum(), searched[box].sum())
        assert box_counts(*planes, 1, r0, r1, c0, c1, (cols + 7) // 8) == want
