"""The planning graph: blocks of k x k grid cells, each split into the connected pieces
of its traversable cells, so that planning cost does not grow with the grid's
resolution.

A cell is **traversable** when it is known free (the LiDAR crossed it or the camera
searched it; free ground truth for the oracles) and not lethal (``costmap``). Block b
(block row b // bcols, column b % bcols) holds cells rows ``br*k .. br*k+k-1``, cols
``bc*k .. bc*k+k-1`` (clipped at the grid's edge). Its traversable cells, joined
4-connected inside the block, form up to ``MAX_COMPONENTS`` *components*; node
``b * MAX_COMPONENTS + a`` is component a of block b. (A fifth or later piece of one
block, a sliver between several obstacles, is left out: planning stays on the safe
side.)

- ``label[cell]``: 0 (not traversable or left out) or 1 + its component.
- ``mask_e[b]`` / ``mask_n[b]``: bit ``4 a + a2`` is set when a cell of component a of
  block b is 4-adjacent to a cell of component a2 of the block east (north) of it.
  The fine grid's moves join the same cells as its 4-adjacency (a diagonal step needs
  both side cells), so two cells are joined in the fine grid exactly when their nodes
  are joined here: reachability is exact, distances are block-sized.
- ``ncost[node]``: the mean inflation cost of the component's cells.
- ``cand[2 node + m]``: the component's candidate waypoint for method m (``CAMERA``,
  ``MAP``; the most clear of its candidate cells), -1 if none.
- ``ucount[2 b + m]``: cells of block b that count for method m's utility.

With k = 1 (grids as coarse as the planning resolution) a block is a cell, and the
planner reads labels only (``label_cells``: 1 + the cell's inflation cost); candidates
and utility are then taken per cell on the fly. On the robot's map each env keeps its
labels and relabels only the cells within the inflation radius of the 8 x 8 tiles its
sensors changed (``update_labels``).

Finer grids keep these arrays per env and rebuild only the blocks whose cells' inputs
changed (the env's dirty list: cells the sensors changed and their neighbours, blocks
within the inflation radius of new obstacles).
"""

import numpy as np
from numba import njit

from toolkit.frontier.constants import CAMERA, MAP, MAX_COMPONENTS, Q_STEPS
from toolkit.frontier.costmap import DIRTY_FRONT, DIRTY_GRAPH, cell_cost, mark_blocks
from toolkit.sim.bits import popcount, tile_index


@njit(cache=True, inline="always")
def known_free(known, occ, searched, r, c, tcols):
    """Free to the robot: the LiDAR crossed the cell (known, not occupied) or the
    camera searched it (the camera only ever searches free cells)."""
    word, mask = tile_index(r, c, tcols)
    return (((known[word] & ~occ[word]) | searched[word]) & mask) != 0


@njit(cache=True, inline="always")
def is_unknown(known, searched, r, c, tcols):
    word, mask = tile_index(r, c, tcols)
    return ((known[word] | searched[word]) & mask) == 0


@njit(cache=True, inline="always")
def traversable(mode_gt, m, r, c):
    """See the module doc; (r, c) must lie inside the grid of ``m`` (a ``MapView``),
    planned on by the ground truth where ``mode_gt`` (``m.mode_gt``)."""
    k = r * m.cols + c
    if m.clear[k] < m.lethal:
        return False
    if mode_gt:
        return m.grids[m.off + k] == 0
    return known_free(m.known, m.occ, m.searched, r, c, (m.cols + 7) >> 3)


@njit(cache=True, inline="always")
def utility_bits(method, known, occ, searched):
    """The bits of three words of the planes (or rows of them) whose cells count for the
    utility: camera, unsearched and not known-occupied; map, unknown (neither crossed by
    the LiDAR nor searched). Bits beyond the grid are the caller's to mask."""
    if method == CAMERA:
        return ~(searched | (known & occ))
    return ~(known | searched)


@njit(cache=True, inline="always")
def utility_cell(method, known, occ, searched, mask):
    """The cell of bit ``mask`` (``tile_index``) counts for the utility (``utility_bits``).
    Takes the cell's three tile words, not the planes: it is called for every cell of a
    window."""
    return (utility_bits(method, known, occ, searched) & mask) != 0


@njit(cache=True)
def label_cells(m, label):
    """k = 1: ``label`` = 1 + the cell's inflation cost (``costmap.cell_cost``, at most
    100) on traversable cells of ``m`` (a ``MapView``), else 0 (every cell): the graph
    search then reads one byte per cell."""
    # A constant mode compiles a loop of its own, free of the test of the mode.
    if m.mode_gt:
        _label_box(True, m, label, 0, m.rows, 0, m.cols)
        return
    # On the robot's map a cell neither known nor searched is never traversable: label
    # only the tiles' box about what it has sensed, zero the rest.
    rows = m.rows
    cols = m.cols
    tcols = (cols + 7) >> 3
    r0, r1, c0, c1 = rows, 0, cols, 0
    for w in range(((rows + 7) >> 3) * tcols):
        if (m.known[w] | m.searched[w]) != 0:
            tr = w // tcols
            tc = w - tr * tcols
            r0, r1, c0, c1 = min(r0, 8 * tr), max(r1, 8 * tr + 8), min(c0, 8 * tc), max(c1, 8 * tc + 8)
    label[:rows * cols] = 0
    _label_box(False, m, label, r0, min(r1, rows), c0, min(c1, cols))


@njit(cache=True)
def update_labels(m, label, seen_known, seen_searched, reach):
    """k = 1 on the robot's map: bring ``label`` (as ``label_cells`` writes it) up to
    date by relabelling, around every 8 x 8 tile whose known or searched bits changed
    since the last call (``seen_known``, ``seen_searched``: the tiles as then, updated
    here), the cells within ``reach`` of it (the inflation radius). A label reads the
    cell's bits and its clearance; the clearance changes only within ``reach`` of a new
    obstacle, which is a newly known cell. Returns the tiles that changed."""
    rows = m.rows
    cols = m.cols
    tcols = (cols + 7) >> 3
    tiles = take_changed_tiles(m, seen_known, seen_searched)
    for w in tiles:
        tr = w // tcols
        tc = w - tr * tcols
        _label_box(False, m, label, max(8 * tr - reach, 0), min(8 * tr + 8 + reach, rows), max(8 * tc - reach, 0),
                   min(8 * tc + 8 + reach, cols))
    return len(tiles)


@njit(cache=True)
def take_changed_tiles(m, seen_known, seen_searched):
    """The 8 x 8 tiles (words) of ``m`` whose known or searched bits differ from
    ``seen_known`` and ``seen_searched`` (the tiles as last seen), which take them."""
    known = m.known
    searched = m.searched
    words = ((m.rows + 7) >> 3) * ((m.cols + 7) >> 3)
    tiles = np.empty(words, np.int64)
    n = 0
    for w in range(words):
        if known[w] != seen_known[w] or searched[w] != seen_searched[w]:
            seen_known[w] = known[w]
            seen_searched[w] = searched[w]
            tiles[n] = w
            n += 1
    return tiles[:n]


@njit(cache=True)
def _label_box(mode_gt, m, label, r0, r1, c0, c1):
    """``label_cells``' rule for rows r0..r1-1, columns c0..c1-1 of the grid."""
    cols = m.cols
    clear = m.clear
    table = m.table
    # ``traversable`` and ``cell_cost`` written out: helpers taking the arrays kept their
    # reference counts at every cell
    lethal = m.lethal
    grids = m.grids
    off = m.off
    known = m.known
    occ = m.occ
    searched = m.searched
    tcols = (cols + 7) >> 3
    top = table.shape[0] - 1
    for r in range(r0, r1):
        for c in range(c0, c1):
            k = r * cols + c
            q = clear[k]
            free = False
            if q >= lethal:
                if mode_gt:
                    free = grids[off + k] == 0
                else:
                    word, bit = tile_index(r, c, tcols)
                    free = (((known[word] & ~occ[word]) | searched[word]) & bit) != 0
            label[k] = 1 + table[min(int(q * Q_STEPS), top)] if free else 0


@njit(cache=True)
def is_candidate(method, known, occ, searched, rows, cols, r, c):
    """The frontier test of a traversable cell.

    Camera: the cell lies on the boundary of the searched region, on either side: it
    and an 8-neighbour differ in searched, and the unsearched one of the two is not
    known-occupied. Map: a 4-neighbour inside the grid is unknown.

    The rule cell by cell: the planners apply it by whole words (``candidate_plane``
    at k = 1, ``rebuild_fronts`` on blocks), which the tests check against this.
    """
    tcols = (cols + 7) >> 3
    if method == CAMERA:
        w0, m0 = tile_index(r, c, tcols)
        s = (searched[w0] & m0) != 0
        for dr in range(-1, 2):
            rr = r + dr
            if rr < 0 or rr >= rows:
                continue
            for dc in range(-1, 2):
                cc = c + dc
                if cc < 0 or cc >= cols or (dr == 0 and dc == 0):
                    continue
                w2, m2 = tile_index(rr, cc, tcols)
                sn = (searched[w2] & m2) != 0
                if sn == s:
                    continue
                if not s:
                    return True
                if ((known[w2] & occ[w2]) & m2) == 0:  # the unsearched neighbour is not known-occupied
                    return True
        return False
    for m in range(4):
        rr = r + (1 if m == 0 else -1 if m == 1 else 0)
        cc = c + (1 if m == 2 else -1 if m == 3 else 0)
        if rr < 0 or cc < 0 or rr >= rows or cc >= cols:
            continue
        if is_unknown(known, searched, rr, cc, tcols):
            return True
    return False


#: Columns 0 and 7 of a tile word (bit = 8 row + column).
_COL0 = np.uint64(0x0101010101010101)
_COL7 = np.uint64(0x8080808080808080)


@njit(cache=True, inline="always")
def _word(plane, valid, tr, tc, trows, tcols):
    """Word (tr, tc) of ``plane`` masked by ``valid``'s, 0 off the tile grid."""
    if tr < 0 or tc < 0 or tr >= trows or tc >= tcols:
        return np.uint64(0)
    w = tr * tcols + tc
    return plane[w] & valid[w]


@njit(cache=True, inline="always")
def _row_shift(mid, east, west, dc):
    """Each cell's neighbour in column c + dc (-1, 0, 1) of a tile row's words."""
    if dc == 1:
        return ((mid >> np.uint64(1)) & ~_COL7) | ((east & _COL0) << np.uint64(7))
    if dc == -1:
        return ((mid << np.uint64(1)) & ~_COL0) | ((west & _COL7) >> np.uint64(7))
    return mid


@njit(cache=True)
def grid_valid(rows, cols, valid):
    """uint64 tile plane ``valid``: the cells inside a rows x cols grid."""
    tcols = (cols + 7) >> 3
    for tr in range((rows + 7) >> 3):
        n_rows = min(8, rows - 8 * tr)
        for tc in range(tcols):
            n_cols = min(8, cols - 8 * tc)
            row = (np.uint64(1) << np.uint64(n_cols)) - np.uint64(1)
            word = np.uint64(0)
            for r in range(n_rows):
                word |= row << np.uint64(8 * r)
            valid[tr * tcols + tc] = word


@njit(cache=True)
def dilate(plane, valid, rows, cols, diagonal, out):
    """``out`` = the cells with a neighbour (8-neighbour with ``diagonal``, else
    4-neighbour) inside the grid in ``plane`` (both uint64 tile planes; ``valid`` the
    grid's cells, ``grid_valid``), a tile word at a time with its 8 neighbour words."""
    tcols = (cols + 7) >> 3
    trows = (rows + 7) >> 3
    eight = np.uint64(8)
    top = np.uint64(56)
    for tr in range(trows):
        for tc in range(tcols):
            acc = np.uint64(0)
            for dr in range(-1, 2):
                # the rows r + dr of every cell: this tile row's words shifted by a row,
                # filled from the tile row above or below
                for dc in range(-1, 2):
                    if dr == 0 and dc == 0 or not diagonal and dr != 0 and dc != 0:
                        continue
                    m0 = _row_shift(_word(plane, valid, tr, tc, trows, tcols),
                                    _word(plane, valid, tr, tc + 1, trows, tcols),
                                    _word(plane, valid, tr, tc - 1, trows, tcols), dc)
                    if dr == 0:
                        acc |= m0
                        continue
                    n0 = _row_shift(_word(plane, valid, tr + dr, tc, trows, tcols),
                                    _word(plane, valid, tr + dr, tc + 1, trows, tcols),
                                    _word(plane, valid, tr + dr, tc - 1, trows, tcols), dc)
                    if dr == 1:  # row r + 1: bit + 8; row 7 from the next tile row's row 0
                        acc |= (m0 >> eight) | (n0 << top)
                    else:
                        acc |= (m0 << eight) | (n0 >> top)
            out[tr * tcols + tc] = acc & valid[tr * tcols + tc]


@njit(cache=True)
def candidate_plane(method, known, occ, searched, rows, cols, valid, work, out):
    """uint64 tile plane ``out``: every cell of a rows x cols robot map that passes
    ``is_candidate`` (traversability aside), by whole words; ``work`` (2, words) is
    scratch."""
    n = ((rows + 7) >> 3) * ((cols + 7) >> 3)
    a = work[0]
    b = work[1]
    if method == CAMERA:
        # unsearched beside a searched cell, or searched beside an unsearched cell that
        # is not known-occupied
        dilate(searched, valid, rows, cols, True, a)
        for w in range(n):
            b[w] = ~searched[w] & ~(known[w] & occ[w])
        dilate(b, valid, rows, cols, True, out)
        for w in range(n):
            out[w] = ((~searched[w] & a[w]) | (searched[w] & out[w])) & valid[w]
        return
    for w in range(n):
        a[w] = ~(known[w] | searched[w])
    dilate(a, valid, rows, cols, False, out)


_U1 = np.uint64(1)
_BYTE = np.uint64(0xFF)


@njit(cache=True)
def row_bits(plane, r, c0, n, rows, cols, tcols):
    """uint64 whose bit j is cell (r, c0 + j) of a tile plane, 0 <= j < n <= 64; cells
    outside the grid read 0."""
    out = np.uint64(0)
    if r < 0 or r >= rows:
        return out
    lo = max(c0, 0)
    hi = min(c0 + n, cols)
    if hi <= lo:
        return out
    shift = np.uint64((r & 7) * 8)
    base = (r >> 3) * tcols
    for tc in range(lo >> 3, ((hi - 1) >> 3) + 1):
        byte = (plane[base + tc] >> shift) & _BYTE
        at = tc * 8 - c0
        out |= byte << np.uint64(at) if at >= 0 else byte >> np.uint64(-at)
    width = hi - lo
    mask = (np.uint64(0xFFFFFFFFFFFFFFFF) if width == 64 else (_U1 << np.uint64(width)) - _U1) << np.uint64(lo - c0)
    return out & mask


@njit(cache=True, inline="always")
def _spread(x):
    """x and its two horizontal neighbours."""
    return x | (x << _U1) | (x >> _U1)


@njit(cache=True, inline="always")
def block_bounds(g, b):
    """Rows r0..r1-1, cols c0..c1-1 of block b of graph ``g``: (r0, c0, r1, c1)."""
    br = b // g.bcols
    bc = b - br * g.bcols
    return br * g.k, bc * g.k, min(br * g.k + g.k, g.rows), min(bc * g.k + g.k, g.cols)


@njit(cache=True)
def rebuild_graphs(m, g, blocks, count, flags, stack):
    """Labels, component counts and node costs (see the module doc) of the first
    ``count`` blocks of ``blocks`` whose ``flags`` hold ``DIRTY_GRAPH``, on map ``m``
    (a ``MapView``) into graph ``g`` (a ``PlanGraph``), then the join masks that touch
    them; ``stack`` is int64 scratch of at least k * k entries."""
    rows, cols, lethal = m.rows, m.cols, m.lethal
    known, occ, searched, clear, table = m.known, m.occ, m.searched, m.clear, m.table
    label, ncost, ncomp, mask_e, mask_n = g.label, g.ncost, g.ncomp, g.mask_e, g.mask_n
    tcols = (cols + 7) >> 3
    for j in range(count):
        b = blocks[j]
        if flags[b] & DIRTY_GRAPH == 0:
            continue
        r0, c0, r1, c1 = block_bounds(g, b)
        n = c1 - c0
        for r in range(r0, r1):
            if m.mode_gt:
                for c in range(c0, c1):
                    label[r * cols + c] = 255 if traversable(True, m, r, c) else 0  # 255: traversable, not yet labelled
                continue
            kf = ((row_bits(known, r, c0, n, rows, cols, tcols) & ~row_bits(occ, r, c0, n, rows, cols, tcols))
                  | row_bits(searched, r, c0, n, rows, cols, tcols))
            for c in range(c0, c1):
                free = (kf >> np.uint64(c - c0)) & _U1
                label[r * cols + c] = 255 if free != 0 and clear[r * cols + c] >= lethal else 0
        comps = 0
        for r in range(r0, r1):
            for c in range(c0, c1):
                if label[r * cols + c] != 255:
                    continue
                comps += 1
                lab = comps if comps <= MAX_COMPONENTS else 254  # 254: left out
                label[r * cols + c] = lab
                stack[0] = r * cols + c
                top = 1
                total = 0
                n = 0
                while top > 0:
                    top -= 1
                    kk = stack[top]
                    total += cell_cost(clear, kk, table)
                    n += 1
                    rr = kk // cols
                    cc = kk - rr * cols
                    for d in range(4):
                        nr = rr + (1 if d == 0 else -1 if d == 1 else 0)
                        nc = cc + (1 if d == 2 else -1 if d == 3 else 0)
                        if r0 <= nr < r1 and c0 <= nc < c1 and label[nr * cols + nc] == 255:
                            label[nr * cols + nc] = lab
                            stack[top] = nr * cols + nc
                            top += 1
                if lab <= MAX_COMPONENTS:
                    ncost[b * MAX_COMPONENTS + lab - 1] = min(total // n, 255)
        if comps > MAX_COMPONENTS:
            for r in range(r0, r1):
                for c in range(c0, c1):
                    if label[r * cols + c] == 254:
                        label[r * cols + c] = 0
        ncomp[b] = min(comps, MAX_COMPONENTS)
    for j in range(count):
        if flags[blocks[j]] & DIRTY_GRAPH:
            refresh_masks(label, mask_e, mask_n, rows, cols, g.k, g.bcols, g.brows, blocks[j])


@njit(cache=True)
def rebuild_fronts(m, g, blocks, count, rowbuf):
    """Candidate waypoints per component and utility counts of the first ``count``
    blocks of ``blocks`` of graph ``g`` on map ``m``, the per-cell tests of
    ``is_candidate`` and ``utility_cell`` done a block row at a time on bit masks (bit
    j = column c0 - 1 + j; ``rowbuf`` uint64 (3, k + 2) scratch; k <= 60)."""
    rows, cols = m.rows, m.cols
    known, occ, searched, clear = m.known, m.occ, m.searched, m.clear
    label, cand, ucount = g.label, g.cand, g.ucount
    tcols = (cols + 7) >> 3
    # rows r0 - 1 .. r1: searched, unsearched-and-not-known-occupied, unknown (in grid)
    S = rowbuf[0]
    U = rowbuf[1]
    Z = rowbuf[2]
    for jb in range(count):
        b = blocks[jb]
        r0, c0, r1, c1 = block_bounds(g, b)
        n = c1 - c0
        w = n + 2
        inner = ((_U1 << np.uint64(n)) - _U1) << _U1
        for i in range(r1 - r0 + 2):
            r = r0 - 1 + i
            kn = row_bits(known, r, c0 - 1, w, rows, cols, tcols)
            oc = row_bits(occ, r, c0 - 1, w, rows, cols, tcols)
            se = row_bits(searched, r, c0 - 1, w, rows, cols, tcols)
            inside = np.uint64(0)
            if 0 <= r < rows:
                lo = max(c0 - 1, 0) - (c0 - 1)
                hi = min(c0 - 1 + w, cols) - (c0 - 1)
                inside = ((_U1 << np.uint64(hi - lo)) - _U1) << np.uint64(lo)
            S[i] = se
            U[i] = utility_bits(CAMERA, kn, oc, se) & inside
            Z[i] = utility_bits(MAP, kn, oc, se) & inside
        base = b * MAX_COMPONENTS
        for j in range(2 * MAX_COMPONENTS):
            cand[2 * base + j] = -1
        count_cam = 0
        count_map = 0
        for i in range(1, r1 - r0 + 1):
            r = r0 + i - 1
            count_cam += popcount(U[i] & inner)
            count_map += popcount(Z[i] & inner)
            t = np.uint64(0)
            for c in range(c0, c1):
                if label[r * cols + c] > 0:
                    t |= _U1 << np.uint64(c - c0 + 1)
            if t == 0:
                continue
            ds = _spread(S[i - 1]) | _spread(S[i]) | _spread(S[i + 1])
            du = _spread(U[i - 1]) | _spread(U[i]) | _spread(U[i + 1])
            cam = t & ((~S[i] & ds) | (S[i] & du))
            mp = t & ((Z[i] << _U1) | (Z[i] >> _U1) | Z[i - 1] | Z[i + 1])
            for method in range(2):
                bits = cam if method == CAMERA else mp
                j = 1
                while bits != 0 and j <= n:
                    if (bits >> np.uint64(j)) & _U1:
                        kk = r * cols + c0 + j - 1
                        slot = 2 * (base + int(label[kk]) - 1) + method
                        if cand[slot] < 0 or clear[kk] > clear[cand[slot]]:
                            cand[slot] = kk
                    j += 1
        ucount[2 * b] = count_cam
        ucount[2 * b + 1] = count_map


@njit(cache=True)
def edge_mask(label, rows, cols, k, bcols, b, east):
    """The 16-bit join mask between block b (k x k cells of a rows x cols grid,
    ``bcols`` blocks a row) and its east (``east``) or north neighbour, from the
    cells' ``label`` (see the module doc)."""
    br = b // bcols
    bc = b - br * bcols
    r0, c0, r1, c1 = br * k, bc * k, min(br * k + k, rows), min(bc * k + k, cols)
    mask = 0
    if east:
        if c1 >= cols:
            return 0
        for r in range(r0, r1):
            la = label[r * cols + c1 - 1]
            lb = label[r * cols + c1]
            if la > 0 and lb > 0:
                mask |= 1 << ((int(la) - 1) * MAX_COMPONENTS + int(lb) - 1)
    else:
        if r1 >= rows:
            return 0
        for c in range(c0, c1):
            la = label[(r1 - 1) * cols + c]
            lb = label[r1 * cols + c]
            if la > 0 and lb > 0:
                mask |= 1 << ((int(la) - 1) * MAX_COMPONENTS + int(lb) - 1)
    return mask


@njit(cache=True, inline="always")
def refresh_masks(label, mask_e, mask_n, rows, cols, k, bcols, brows, b):
    """Recompute the four join masks that touch block b (``edge_mask``)."""
    br = b // bcols
    bc = b - br * bcols
    mask_e[b] = edge_mask(label, rows, cols, k, bcols, b, True) if bc + 1 < bcols else 0
    mask_n[b] = edge_mask(label, rows, cols, k, bcols, b, False) if br + 1 < brows else 0
    if bc > 0:
        mask_e[b - 1] = edge_mask(label, rows, cols, k, bcols, b - 1, True)
    if br > 0:
        mask_n[b - bcols] = edge_mask(label, rows, cols, k, bcols, b - bcols, False)


@njit(cache=True)
def mark_knowledge(m, g, em, i):
    """Add to env i's dirty list (``em``, the ``EnvMaps``) the blocks of ``g`` of every
    8 x 8 tile of ``m`` whose known or searched bits changed since they were last seen
    (their graph too), and the blocks within one cell of it (a cell's candidate test
    reads its neighbours), and record the tiles as seen."""
    dirty, dirty_list, dirty_n = em.dirty[i], em.dirty_list[i], em.dirty_n
    tcols = (m.cols + 7) >> 3
    for word in take_changed_tiles(m, em.seen_known[i], em.seen_searched[i]):
        tr = word // tcols
        tc = word - tr * tcols
        mark_blocks(dirty, dirty_list, dirty_n, i, g, tr * 8 - 1, tr * 8 + 8, tc * 8 - 1, tc * 8 + 8, DIRTY_FRONT)
        mark_blocks(dirty, dirty_list, dirty_n, i, g, tr * 8, tr * 8 + 7, tc * 8, tc * 8 + 7, DIRTY_GRAPH)


@njit(cache=True)
def rebuild_dirty(m, g, em, i, graph, stack, rowbuf):
    """Rebuild every block of ``g`` on env i's dirty list (``em``; its graph too where
    flagged, with ``graph``: the oracles' graph is fixed) from map ``m`` and empty the
    list. Returns the blocks rebuilt."""
    dirty = em.dirty[i]
    blocks = em.dirty_list[i]
    n = em.dirty_n[i]
    if graph:
        rebuild_graphs(m, g, blocks, n, dirty, stack)
    rebuild_fronts(m, g, blocks, n, rowbuf)
    for j in range(n):
        dirty[blocks[j]] = 0
    em.dirty_n[i] = 0
    return n


@njit(cache=True)
def build_graph(m, g, stack):
    """The graph ``g`` of every block of map ``m`` (the oracles' fixed graph of a world;
    tests)."""
    nb = g.brows * g.bcols
    rebuild_graphs(m, g, np.arange(nb, dtype=np.int32), nb, np.full(nb, DIRTY_GRAPH, np.uint8), stack)
