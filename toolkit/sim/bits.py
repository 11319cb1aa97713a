"""Bit planes in 8 x 8-cell tiles: one uint64 word per tile.

Cell (r, c) of a world with ``tcols = ceil(cols / 8)`` tiles per row is bit
``(r & 7) * 8 + (c & 7)`` of word ``(r >> 3) * tcols + (c >> 3)``. A ray or a camera
window touches one word per 4 m x 4 m tile instead of one cache line per grid row, which
is what keeps the per-env layers of thousands of envs from thrashing the cache.
"""

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic, overload

TILE = 8


@njit(cache=True, inline="always")
def tile_index(r, c, tcols):
    """(word, bit mask) of cell (r, c)."""
    return (r >> 3) * tcols + (c >> 3), np.uint64(1) << np.uint64(((r & 7) << 3) | (c & 7))


@njit(cache=True, inline="always")
def get_bit(plane, r, c, tcols):
    """True when cell (r, c) is set in the uint64 tile plane."""
    word, mask = tile_index(r, c, tcols)
    return (plane[word] & mask) != 0


@njit(cache=True, inline="always")
def set_bit(plane, r, c, tcols):
    """Set cell (r, c); return True when it was clear before."""
    word, mask = tile_index(r, c, tcols)
    old = plane[word]
    plane[word] = old | mask
    return (old & mask) == 0


@njit(cache=True, inline="always")
def box_mask(r0, r1, c0, c1):
    """The bits of one tile's cells in rows r0..r1 and columns c0..c1 (0..7 each)."""
    cols = (np.uint64(0xFF) >> np.uint64(7 - (c1 - c0))) << np.uint64(c0)
    rows = (np.uint64(0xFFFFFFFFFFFFFFFF) >> np.uint64(8 * (7 - (r1 - r0)))) << np.uint64(8 * r0)
    return cols * np.uint64(0x0101010101010101) & rows


def tiles(rows: int, cols: int) -> tuple[int, int]:
    """(tile rows, tile cols) of a rows x cols grid."""
    return (rows + TILE - 1) // TILE, (cols + TILE - 1) // TILE


def plane_words(rows: int, cols: int) -> int:
    """uint64 words of one plane of a rows x cols grid."""
    tr, tc = tiles(rows, cols)
    return tr * tc


def pack_plane(cells: np.ndarray) -> np.ndarray:
    """uint64 tile plane of a (rows, cols) array (nonzero cells set): the inverse of
    ``unpack_plane``; bits beyond the grid's edge are clear."""
    rows, cols = cells.shape
    tr, tc = tiles(rows, cols)
    g = np.zeros((tr * TILE, tc * TILE), bool)
    g[:rows, :cols] = cells != 0
    # tile-major, then the tile's rows; a row's 8 cells are one byte, little bit order
    b = np.packbits(g.reshape(tr, TILE, tc, TILE).transpose(0, 2, 1, 3).reshape(-1, TILE), axis=1, bitorder="little")
    return b.reshape(-1).view("<u8").astype(np.uint64)


def unpack_plane(plane: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """Bool (rows, cols) array of a tile plane (renderers, tests)."""
    tr, tc = tiles(rows, cols)
    # Little-endian words: byte j of a word is tile row j, its bits (little order) the
    # tile's columns.
    b = np.unpackbits(plane[: tr * tc].astype("<u8").view(np.uint8), bitorder="little")
    return b.reshape(tr, tc, TILE, TILE).transpose(0, 2, 1, 3).reshape(tr * TILE, tc * TILE)[:rows, :cols].astype(bool)


# A box of cells, int64 (4,): first row, last row, first column, last column. The
# sensors widen an env's box over each cell they mark, so a reset clears those tiles
# only, not a whole plane (3.4 MB per env at 0.1 m cells).
EMPTY_BOX = (1 << 62, -1, 1 << 62, -1)


@njit(cache=True, inline="always")
def empty_box(box):
    """Make ``box`` empty."""
    box[0], box[1], box[2], box[3] = EMPTY_BOX


@njit(cache=True, inline="always")
def widen_box(box, r0, r1, c0, c1):
    """Grow ``box`` to cover rows r0..r1 and columns c0..c1."""
    box[0] = min(box[0], r0)
    box[1] = max(box[1], r1)
    box[2] = min(box[2], c0)
    box[3] = max(box[3], c1)


@njit(cache=True)
def clear_box(plane, box, rows, cols):
    """Clear the tiles of ``plane`` (uint64 tile plane of a rows x cols grid) that hold
    cells of ``box`` inside the grid."""
    r0 = max(box[0], 0)
    r1 = min(box[1], rows - 1)
    c0 = max(box[2], 0)
    c1 = min(box[3], cols - 1)
    if r0 > r1 or c0 > c1:
        return
    tcols = (cols + TILE - 1) >> 3
    for t in range(r0 >> 3, (r1 >> 3) + 1):
        for word in range(t * tcols + (c0 >> 3), t * tcols + (c1 >> 3) + 1):
            plane[word] = 0


def unsigned(x):
    """``x`` as an unsigned 64-bit integer, a negative one wrapping to a huge one (so
    ``unsigned(r) >= rows`` tests both ends at once), in compiled and plain Python."""
    return np.uint64(int(x) & 0xFFFFFFFFFFFFFFFF)


@overload(unsigned)
def _unsigned_jit(x):
    return lambda x: np.uint64(x)


def prefetch(planes, i, word):
    """Ask the CPU to start loading ``planes[i, word]`` (a uint64 (N, words) array) into
    its cache; no effect on results (without JIT, nothing)."""


@intrinsic
def _prefetch(typingctx, planes, i, word):
    if not (isinstance(planes, types.Array) and planes.ndim == 2):
        return None

    def codegen(context, builder, sig, args):
        array = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, sig.args[0], array, args[1:], wraparound=False)
        byte_ptr = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = builder.module.declare_intrinsic(
            "llvm.prefetch", [byte_ptr], ir.FunctionType(ir.VoidType(), [byte_ptr, i32, i32, i32]))
        builder.call(fn, [builder.bitcast(ptr, byte_ptr), i32(0), i32(3), i32(1)])  # read, keep, data
        return context.get_dummy_value()

    return types.void(planes, i, word), codegen


@overload(prefetch)
def _prefetch_jit(planes, i, word):
    return lambda planes, i, word: _prefetch(planes, i, word)


def popcount(x):
    """Set bits of a uint64 (one instruction when compiled)."""
    return bin(int(x) & 0xFFFFFFFFFFFFFFFF).count("1")


@intrinsic
def _ctpop(typingctx, x):
    if not (isinstance(x, types.Integer) and x.bitwidth == 64):
        return None

    def codegen(context, builder, sig, args):
        fn = builder.module.declare_intrinsic("llvm.ctpop", [args[0].type])
        return builder.call(fn, [args[0]])

    # int64, not uint64: a uint64 added to an int count would make it a float
    return types.int64(x), codegen


@overload(popcount)
def _popcount_jit(x):
    return lambda x: _ctpop(x)


@njit(cache=True, inline="always")
def box_counts(known, occupied, searched, i, r0, r1, c0, c1, tcols):
    """(known, occupied, searched) cells of env i's planes (uint64 (N, words)) in rows
    r0..r1 and columns c0..c1, all inside the grid: one masked popcount per tile and
    plane. Occupied counts only known cells (the map's meaning of the bit)."""
    nk = 0
    no = 0
    ns = 0
    for tr in range(r0 >> 3, (r1 >> 3) + 1):
        top = tr << 3
        for tc in range(c0 >> 3, (c1 >> 3) + 1):
            left = tc << 3
            m = box_mask(max(r0 - top, 0), min(r1 - top, 7), max(c0 - left, 0), min(c1 - left, 7))
            word = tr * tcols + tc
            k = known[i, word] & m
            nk += popcount(k)
            no += popcount(k & occupied[i, word])
            ns += popcount(searched[i, word] & m)
    return nk, no, ns


@njit(cache=True)
def prefetch_box(planes, i, r0, r1, c0, c1, rows, cols):
    """Start loading the words of env i's plane (uint64 (N, words), a rows x cols grid)
    that hold rows r0..r1 and columns c0..c1, one per 64-byte cache line: a loop that
    then reads them in an order that waits on each one finds them loaded."""
    c0 = max(c0, 0)
    c1 = min(c1, cols - 1)
    if c0 > c1:
        return
    tcols = (cols + TILE - 1) >> 3
    for t in range(max(r0, 0) >> 3, (min(r1, rows - 1) >> 3) + 1):
        last = t * tcols + (c1 >> 3)
        for word in range(t * tcols + (c0 >> 3), last + 8, 8):
            prefetch(planes, i, min(word, last))
