"""Shortest paths for the planners: Dijkstra over the block graph (``blocks``), a
small escape search for a robot that stands in a lethal cell, and A* on the fine grid
inside the corridor of blocks that the block path crosses.

Costs are integers in hundredths of a fine cell: a step along an axis is 100, a
diagonal 141 (sqrt 2 to 0.03 %), each times (1 + q / 100) for the inflation cost q of
the cell entered (``costmap``); a block step k times that, with the node's mean cost.
Integer costs let a ring of buckets replace the heap (Dial's algorithm).

Every search on the fine grid (the graph's at k = 1, the escape, the corridor's A*)
moves alike: to the 8 neighbours (``neighbour``), a diagonal only where both axis cells
it passes between may be entered too (no corner cutting, ``corner_free``). Each search
tests whether it may enter a neighbour once, in move order, and keeps the answers for
the axis moves as bits, so that the diagonals after them read their side cells there.

Buffers (one thread's, ``state.SearchBuffers``) are reused by every search without
clearing: an entry counts only where ``seen[x] == stamp`` (else the distance is
infinite), ``done[x] == stamp`` marks settled entries; each search takes a new stamp.
Ties settle last-in first. Each field is a contiguous int32 row of one array, which
searched faster than an entry's fields side by side.

(The inner loops' helpers take integers and return integers: under numba 0.68 a
helper that takes arrays keeps their reference counts at every call, inlined or not,
so the graph search writes out its queue operations and its relaxation, the hottest
lines of the planners: docs/results/2026-12-25-planner-array-helpers.md.)
"""

import numpy as np
from numba import njit

from toolkit.frontier.blocks import known_free
from toolkit.frontier.constants import DIAG, MAX_COMPONENTS, ORTH
from toolkit.frontier.costmap import cell_cost
from toolkit.frontier.state import SearchBuffers

#: The 8 moves (row, column steps): 0..3 along an axis (north, south, east, west), then
#: the diagonals 4..7 (NE, NW, SE, SW).
_DR = np.array([1, -1, 0, 0, 1, 1, -1, -1], dtype=np.int64)
_DC = np.array([0, 0, 1, -1, 1, -1, 1, -1], dtype=np.int64)
#: The axis moves (as bits) that each move passes between: N and E for NE, ...; none
#: for an axis move.
_SIDES = np.array([0, 0, 0, 0, 0b0101, 0b1001, 0b0110, 0b1010], dtype=np.int64)


@njit(cache=True, inline="always")
def neighbour(r, c, j, rows, cols):
    """The flat cell that move j leads to from cell (r, c), -1 outside the grid."""
    rr = r + _DR[j]
    cc = c + _DC[j]
    if rr < 0 or cc < 0 or rr >= rows or cc >= cols:
        return -1
    return rr * cols + cc


@njit(cache=True, inline="always")
def corner_free(open_, j):
    """Whether move j may be taken, given bit i of ``open_`` set for each axis move i
    (0..3) whose cell the search may enter: an axis move always, a diagonal one only
    when both axis cells it passes between may be entered (no corner cutting)."""
    return (open_ & _SIDES[j]) == _SIDES[j]


@njit(cache=True, inline="always")
def step_cost(j, q):
    """Cost of move j into a cell of inflation cost q (hundredths)."""
    step = DIAG if j >= 4 else ORTH
    return step + step * q // 100


@njit(cache=True, inline="always")
def buffers(rows, stamp):
    """The ``SearchBuffers`` over the first six rows of int32 (``SEARCH_FIELDS``, n)
    ``rows`` (dist, parent, seen, done, nxt, prv: a ``Scratch`` buffer) with ``stamp``."""
    return SearchBuffers(rows[0], rows[1], rows[2], rows[3], rows[4], rows[5], stamp)


@njit(cache=True, inline="always")
def ring_mask(need):
    """The bucket ring for keys that never lie ``need`` or more apart in the queue: a
    power of two, so that a key's bucket is ``key & mask``; returns the mask."""
    ring = 1
    while ring < need:
        ring <<= 1
    return ring - 1


@njit(cache=True, inline="always")
def _unlink(head, nxt, prv, x, b):
    px = prv[x]
    nx = nxt[x]
    if px >= 0:
        nxt[px] = nx
    else:
        head[b] = nx
    if nx >= 0:
        prv[nx] = px


@njit(cache=True, inline="always")
def _push(head, nxt, prv, x, key, mask):
    b = key & mask
    h = head[b]
    prv[x] = -1
    nxt[x] = h
    if h >= 0:
        prv[h] = x
    head[b] = x


@njit(cache=True, inline="always")
def _seed(head, sb, x, d, key, mask):
    """Queue x as a start of search ``sb`` at distance d, with queue key ``key``."""
    sb.seen[x] = sb.stamp
    sb.dist[x] = d
    sb.parent[x] = -1
    _push(head, sb.nxt, sb.prv, x, key, mask)


@njit(cache=True, inline="always")
def _pop(head, nxt, prv, cur, mask):
    """Take the first entry of the first bucket from key ``cur`` on that holds one (the
    queue is not empty): (entry, its key). The small searches call it; the graph
    search writes it out."""
    while head[cur & mask] < 0:
        cur += 1
    x = head[cur & mask]
    _unlink(head, nxt, prv, x, cur & mask)
    return x, cur


@njit(cache=True, inline="always")
def _relax(head, nxt, prv, dist, seen, parent, stamp, y, x, nd, h, mask):
    """Offer distance ``nd`` to ``y`` from ``x`` (queue key ``nd + h``, ``h`` the
    heuristic of ``y``, 0 for Dijkstra); returns how many entries the queue gained."""
    if seen[y] == stamp:
        if nd >= dist[y]:
            return 0
        _unlink(head, nxt, prv, y, (dist[y] + h) & mask)
        grown = 0
    else:
        grown = 1
    seen[y] = stamp
    dist[y] = nd
    parent[y] = x
    _push(head, nxt, prv, y, nd + h, mask)
    return grown


@njit(cache=True, inline="always")
def row_set(mask, a):
    """Components a2 with bit 4 a + a2 of a join mask (a 4-bit set)."""
    return (mask >> (MAX_COMPONENTS * a)) & 15


@njit(cache=True, inline="always")
def col_set(mask, a2):
    """Components a with bit 4 a + a2 of a join mask."""
    s = 0
    for a in range(MAX_COMPONENTS):
        if (mask >> (MAX_COMPONENTS * a + a2)) & 1:
            s |= 1 << a
    return s


@njit(cache=True, inline="always")
def _through(sset, masks, idx, use_row):
    """Union over components x in ``sset`` of row_set / col_set of masks[idx]."""
    out = 0
    for x in range(MAX_COMPONENTS):
        if (sset >> x) & 1:
            out |= row_set(masks[idx], x) if use_row else col_set(masks[idx], x)
    return out


@njit(cache=True)
def block_neighbours(b, a, bcols, brows, mask_e, mask_n, out_blocks, out_sets):
    """The 8 neighbour blocks of node (b, a) and the component sets it joins there:
    4-adjacent ones from the masks; a diagonal one through either side block (only
    a shortcut, the joins already exist through the side). Returns how many."""
    br = b // bcols
    bc = b - br * bcols
    n = 0
    e = bc + 1 < bcols
    w = bc > 0
    nn = br + 1 < brows
    s = br > 0
    se_ = row_set(mask_e[b], a) if e else 0
    sw_ = col_set(mask_e[b - 1], a) if w else 0
    sn_ = row_set(mask_n[b], a) if nn else 0
    ss_ = col_set(mask_n[b - bcols], a) if s else 0
    for blk, st in ((b + 1, se_), (b - 1, sw_), (b + bcols, sn_), (b - bcols, ss_)):
        if st:
            out_blocks[n] = blk
            out_sets[n] = st
            n += 1
    if e and nn:
        st = _through(se_, mask_n, b + 1, True) | _through(sn_, mask_e, b + bcols, True)
        if st:
            out_blocks[n] = b + bcols + 1
            out_sets[n] = st
            n += 1
    if w and nn:
        st = _through(sw_, mask_n, b - 1, True) | _through(sn_, mask_e, b + bcols - 1, False)
        if st:
            out_blocks[n] = b + bcols - 1
            out_sets[n] = st
            n += 1
    if e and s:
        st = _through(se_, mask_n, b + 1 - bcols, False) | _through(ss_, mask_e, b - bcols, True)
        if st:
            out_blocks[n] = b - bcols + 1
            out_sets[n] = st
            n += 1
    if w and s:
        st = _through(sw_, mask_n, b - 1 - bcols, False) | _through(ss_, mask_e, b - bcols - 1, False)
        if st:
            out_blocks[n] = b - bcols - 1
            out_sets[n] = st
            n += 1
    return n


@njit(cache=True)
def graph_dijkstra(g, seeds, seed_dist, n_seeds, sb, order):
    """Distances over the planning graph ``g`` (a ``PlanGraph``) from the ``n_seeds``
    seed nodes at their ``seed_dist`` into ``sb`` (``SearchBuffers``); returns the
    number of nodes settled, listed by distance in ``order``; ``parent`` of a seed is -1.

    k = 1: nodes are the traversable cells (``label`` = 1 + inflation cost > 0),
    8-connected, a diagonal only between two traversable side cells. k > 1: node
    ``b * MAX_COMPONENTS + a``, joins from the masks, diagonals as block shortcuts.
    """
    k = g.k
    rows = g.rows
    cols = g.cols
    bcols = g.bcols
    label, ncost, mask_e, mask_n = g.label, g.ncost, g.mask_e, g.mask_n
    dist, parent, seen, done, nxt, prv, stamp = sb
    need = DIAG * k * 2 + 1
    for j in range(n_seeds):
        need = max(need, seed_dist[j] + DIAG * k * 2 + 1)
    mask = ring_mask(need)
    head = np.full(mask + 1, -1, np.int64)
    for j in range(n_seeds):  # distinct seeds
        _seed(head, sb, seeds[j], seed_dist[j], seed_dist[j], mask)
    # k = 1: a cell off the grid's border finds its neighbours by fixed offsets.
    off = np.empty(8, np.int64)
    for j in range(8):
        off[j] = _DR[j] * cols + _DC[j]
    queued = n_seeds
    cur = 0
    settled = 0
    nb_blocks = np.empty(8, np.int64)
    nb_sets = np.empty(8, np.int64)
    # Each settled node lists its offers (node, distance) first, then they are relaxed
    # in that order by code written out here: the hottest loop of the planners, where
    # a call of ``_relax`` per offer made the search 4x slower (numba 0.68 keeps the
    # reference counts of the arrays it passes at every call).
    offer = np.empty(8 * MAX_COMPONENTS, np.int64)
    offer_dist = np.empty(8 * MAX_COMPONENTS, np.int64)
    while queued > 0:
        while head[cur & mask] < 0:  # ``_pop``, written out
            cur += 1
        x = head[cur & mask]
        h = nxt[x]
        head[cur & mask] = h
        if h >= 0:
            prv[h] = -1
        queued -= 1
        done[x] = stamp
        order[settled] = x
        settled += 1
        d = dist[x]
        n_offers = 0
        if k == 1:
            r = x // cols
            c = x - r * cols
            inner = 0 < r < rows - 1 and 0 < c < cols - 1
            open_ = 0
            for j in range(8):
                if inner:
                    y = x + off[j]
                else:
                    y = neighbour(r, c, j, rows, cols)
                    if y < 0:
                        continue
                lab = int(label[y])
                if lab == 0:
                    continue
                open_ |= 1 << j
                if done[y] == stamp or not corner_free(open_, j):
                    continue
                offer[n_offers] = y
                offer_dist[n_offers] = d + step_cost(j, lab - 1)  # label = 1 + cost at k = 1
                n_offers += 1
        else:
            b = x // MAX_COMPONENTS
            a = x - b * MAX_COMPONENTS
            nn = block_neighbours(b, a, bcols, g.brows, mask_e, mask_n, nb_blocks, nb_sets)
            for j in range(nn):
                b2 = nb_blocks[j]
                diag = b2 != b + 1 and b2 != b - 1 and b2 != b + bcols and b2 != b - bcols
                step = (DIAG if diag else ORTH) * k
                for a2 in range(MAX_COMPONENTS):
                    if (nb_sets[j] >> a2) & 1 == 0:
                        continue
                    y = b2 * MAX_COMPONENTS + a2
                    if done[y] == stamp:
                        continue
                    offer[n_offers] = y
                    offer_dist[n_offers] = d + step + step * int(ncost[y]) // 100
                    n_offers += 1
        for j in range(n_offers):  # ``_relax``, written out
            y = offer[j]
            nd = offer_dist[j]
            if seen[y] == stamp:
                if nd >= dist[y]:
                    continue
                p = prv[y]  # ``_unlink``, written out
                h = nxt[y]
                if p >= 0:
                    nxt[p] = h
                else:
                    head[dist[y] & mask] = h
                if h >= 0:
                    prv[h] = p
            else:
                seen[y] = stamp
                queued += 1
            dist[y] = nd
            parent[y] = x
            h = head[nd & mask]  # ``_push``, written out
            prv[y] = -1
            nxt[y] = h
            if h >= 0:
                prv[h] = y
            head[nd & mask] = y
    return settled


@njit(cache=True, inline="always")
def node_of(cell, k, cols, bcols, label):
    """The graph node of a traversable cell."""
    if k == 1:
        return cell
    r = cell // cols
    c = cell - r * cols
    return ((r // k) * bcols + c // k) * MAX_COMPONENTS + int(label[cell]) - 1


@njit(cache=True, inline="always")
def escape_ok(m, start, r, c):
    """A cell of map ``m`` (a ``MapView``) the escape from ``start`` (a ``Start``) may
    cross: within ``start.reach`` cells (Chebyshev) of it, free (known free, or the
    ground truth's) and at least ``start.need`` cells clear."""
    if abs(r - start.r) > start.reach or abs(c - start.c) > start.reach or r < 0 or c < 0 or r >= m.rows \
            or c >= m.cols:
        return False
    if m.clear[r * m.cols + c] < start.need:
        return False
    if m.mode_gt:
        return m.grids[m.off + r * m.cols + c] == 0
    return known_free(m.known, m.occ, m.searched, r, c, (m.cols + 7) >> 3)


@njit(cache=True)
def escape(m, g, start, sb, seeds, seed_dist):
    """From a start cell (``start``, a ``Start``) that is not traversable: Dijkstra
    (into ``sb``) over the cells of ``m`` that ``escape_ok`` lets it cross, stopping at
    traversable cells of ``g``, which become the graph search's seeds (their nodes,
    each once, at its least distance). Returns the number of seeds."""
    rows, cols, clear, table = m.rows, m.cols, m.clear, m.table
    label = g.label
    dist, parent, seen, done, nxt, prv, stamp = sb
    mask = ring_mask(2 * DIAG * 2 + 1)
    head = np.full(mask + 1, -1, np.int64)
    _seed(head, sb, start.r * cols + start.c, 0, 0, mask)
    queued = 1
    cur = 0
    n_seeds = 0
    while queued > 0:
        x, cur = _pop(head, nxt, prv, cur, mask)
        queued -= 1
        done[x] = stamp
        if label[x] > 0:  # traversable: a seed, not crossed further
            node = node_of(x, g.k, cols, g.bcols, label)
            j = 0
            while j < n_seeds and seeds[j] != node:
                j += 1
            if j == n_seeds:
                seeds[j] = node
                seed_dist[j] = dist[x]
                n_seeds += 1
            elif dist[x] < seed_dist[j]:
                seed_dist[j] = dist[x]
            continue
        r = x // cols
        c = x - r * cols
        open_ = 0
        for j in range(8):
            y = neighbour(r, c, j, rows, cols)
            if y < 0 or not (label[y] > 0 or escape_ok(m, start, r + _DR[j], c + _DC[j])):
                continue
            open_ |= 1 << j
            if done[y] == stamp or not corner_free(open_, j):
                continue
            nd = dist[x] + step_cost(j, cell_cost(clear, y, table))
            queued += _relax(head, nxt, prv, dist, seen, parent, stamp, y, x, nd, 0, mask)
    return n_seeds


@njit(cache=True, inline="always")
def _octile(r, c, gr, gc):
    dy = abs(r - gr)
    dx = abs(c - gc)
    return DIAG * min(dx, dy) + ORTH * (max(dx, dy) - min(dx, dy))


@njit(cache=True, inline="always")
def corridor_ok(k, cols, bcols, label, mark, mstamp, cell):
    return label[cell] > 0 and mark[node_of(cell, k, cols, bcols, label)] == mstamp


@njit(cache=True)
def corridor_astar(m, g, start, mark, mstamp, goal, sb):
    """A* (into ``sb``) on the fine grid of ``m`` from ``start`` (a ``Start``) to cell
    ``goal`` through traversable cells of ``g`` whose nodes carry ``mark == mstamp``
    (the corridor) and, with ``start.reach`` >= 0, the escape cells around the start
    (``escape_ok``). Same moves and costs as the graph at k = 1; the octile distance is
    the (admissible, consistent) heuristic. True when the goal was reached; ``parent``
    then leads back to the start."""
    rows, cols, clear, table = m.rows, m.cols, m.clear, m.table
    k, bcols, label = g.k, g.bcols, g.label
    dist, parent, seen, done, nxt, prv, stamp = sb
    escapes = start.reach >= 0
    gr = goal // cols
    gc = goal - gr * cols
    mask = ring_mask(4 * DIAG + 1)  # keys grow by at most a step's cost plus the heuristic's change
    head = np.full(mask + 1, -1, np.int64)
    h0 = _octile(start.r, start.c, gr, gc)
    _seed(head, sb, start.r * cols + start.c, 0, h0, mask)
    queued = 1
    cur = h0
    while queued > 0:
        x, cur = _pop(head, nxt, prv, cur, mask)
        queued -= 1
        done[x] = stamp
        if x == goal:
            return True
        r = x // cols
        c = x - r * cols
        open_ = 0
        for j in range(8):
            y = neighbour(r, c, j, rows, cols)
            if y < 0 or not (corridor_ok(k, cols, bcols, label, mark, mstamp, y)
                             or escapes and escape_ok(m, start, r + _DR[j], c + _DC[j])):
                continue
            open_ |= 1 << j
            if done[y] == stamp or not corner_free(open_, j):
                continue
            nd = dist[x] + step_cost(j, cell_cost(clear, y, table))
            h = _octile(r + _DR[j], c + _DC[j], gr, gc)
            queued += _relax(head, nxt, prv, dist, seen, parent, stamp, y, x, nd, h, mask)
    return False
