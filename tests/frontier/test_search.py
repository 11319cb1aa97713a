"""``toolkit.frontier.search``: Dial's Dijkstra over the planning graph against a slow
heapq reference, the escape search by hand, and the corridor A*: optimal with the whole
grid as corridor, and always successful along a graph path."""

import heapq

import numpy as np
import pytest

from tests.frontier.maps import F, O, U, buffers, clear_of, map_view, plan_graph, robot_planes
from tests.frontier.test_blocks import Graph
from toolkit.frontier.blocks import label_cells
from toolkit.frontier.constants import DIAG, MAX_COMPONENTS, ORTH
from toolkit.frontier.costmap import cell_cost, cost_table
from toolkit.frontier.search import corner_free, corridor_astar, escape, graph_dijkstra, neighbour, node_of, ring_mask
from toolkit.frontier.state import Start


def fine_labels(codes, lethal, cap, table=None):
    """The ``MapView`` and k = 1 labels (1 + inflation cost) of a known map."""
    codes = np.asarray(codes, np.uint8)
    rows, cols = codes.shape
    known, occ = robot_planes(codes)
    m = map_view(known, occ, np.zeros_like(known), clear_of(codes == O, cap), rows, cols, lethal, table)
    label = np.zeros(rows * cols, np.uint8)
    label_cells(m, label)
    return m, label


def run_k1(codes, start, lethal=0.0, cap=1.0, table=None, bufs=None, stamp=1):
    """Distances {(r, c): cost} of a k = 1 graph search from ``start``."""
    codes = np.asarray(codes, np.uint8)
    rows, cols = codes.shape
    m, label = fine_labels(codes, lethal, cap, table)
    sb, order = buffers(rows * cols) if bufs is None else bufs
    sb = sb._replace(stamp=stamp)
    n = graph_dijkstra(plan_graph(rows, cols, 1, label), np.array([start[0] * cols + start[1]]), np.zeros(1, np.int64),
                       1, sb, order)
    settled = order[:n].copy()
    got = {(int(x) // cols, int(x) % cols): int(sb.dist[x]) for x in settled}
    assert len(got) == n and (sb.seen[settled] == stamp).all() and (sb.done[settled] == stamp).all()
    return got, settled, sb.dist, sb.parent, label.reshape(rows, cols), m.clear


def slow_dijkstra(label, clear, table, start):
    """heapq Dijkstra over traversable cells (label > 0), 8-connected, a diagonal only
    between traversable side cells; a step costs base + base * q // 100 for the cost q
    of the cell entered."""
    rows, cols = label.shape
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
                rr, cc = r + dr, c + dc
                if (dr == dc == 0) or not (0 <= rr < rows and 0 <= cc < cols) or not label[rr, cc]:
                    continue
                diag = dr != 0 and dc != 0
                if diag and not (label[r, cc] and label[rr, c]):
                    continue
                base = DIAG if diag else ORTH
                nd = d + base + base * int(cell_cost(clear, rr * cols + cc, table)) // 100
                if nd < dist.get((rr, cc), 1 << 60):
                    dist[(rr, cc)] = nd
                    heapq.heappush(heap, (nd, (rr, cc)))
    return dist


def test_edge_costs_are_hundredths_of_a_cell():
    assert (ORTH, DIAG) == (100, 141)


def test_open_space_uses_diagonals():
    # 3 x 3 known free, no inflation, point robot at (0, 0): (1,1) 141, (1,2) 241, (2,2) 282
    got, *_ = run_k1(np.full((3, 3), F), (0, 0))
    assert got == {(0, 0): 0, (0, 1): 100, (1, 0): 100, (1, 1): 141, (0, 2): 200, (2, 0): 200,
                   (1, 2): 241, (2, 1): 241, (2, 2): 282}


def test_no_corner_cutting():
    # A wall in the middle: every diagonal touches it as a side cell, so paths go round
    # on axis steps: (2, 2) is 400, not 100 + 141 + 100.
    codes = np.full((3, 3), F)
    codes[1, 1] = O
    got, *_ = run_k1(codes, (0, 0))
    assert got == {(0, 0): 0, (0, 1): 100, (1, 0): 100, (0, 2): 200, (2, 0): 200,
                   (1, 2): 300, (2, 1): 300, (2, 2): 400}


def test_inflation_raises_the_cost_of_cells_near_walls_by_hand():
    # A corridor 1 x 6 between walls (rows 0 and 2 occupied, row 1 free), cells of
    # 0.1 m, lethal 0 (a point), inflation radius 2 cells, factor 10 / m. Every row-1
    # cell is 0.5 cells from the walls above and below: q = 100 exp(-10 * 0.1 * 0.5)
    # = 60.7 -> 61 (table bin 8 = 0.5 cells). A step costs 100 + 61 = 161.
    codes = np.array([[O] * 6, [F] * 6, [O] * 6])
    table = cost_table(0.0, 2.0, 10.0, 0.1)
    assert table[8] == 61
    got, *_ = run_k1(codes, (1, 0), cap=2.0, table=table)
    # the row's ends are 0.5 cells from the grid's edge too: same cost
    assert got == {(1, c): 161 * c for c in range(6)}


@pytest.mark.parametrize("need, mask", [(1, 0), (2, 1), (283, 511), (512, 511), (513, 1023)])
def test_the_bucket_ring_is_the_least_power_of_two_that_holds_the_keys(need, mask):
    assert ring_mask(need) == mask


@pytest.mark.parametrize("lethal", [0.0, 1.0])
def test_dijkstra_matches_a_slow_reference_on_random_maps(lethal):
    rng = np.random.default_rng(17 + int(lethal))
    shape = (11, 13)
    bufs = buffers(shape[0] * shape[1])  # reused, never cleared: the stamps must do it
    table = cost_table(lethal, 3.0, 4.0, 0.1)
    big = 0
    for case in range(30):
        codes = rng.choice([U, F, O], size=shape, p=[0.12, 0.8, 0.08]).astype(np.uint8)
        _, label = fine_labels(codes, lethal, 3.0, table)
        cells = np.argwhere(label.reshape(shape) > 0)
        if not len(cells):
            continue
        start = tuple(int(v) for v in cells[rng.integers(len(cells))])
        got, settled, dist, parent, lab, clear = run_k1(codes, start, lethal, 3.0, table, bufs, case + 1)
        assert got == slow_dijkstra(lab, clear, table, start), case
        d = dist[settled]
        assert settled[0] == start[0] * shape[1] + start[1] and d[0] == 0 and (np.diff(d) >= 0).all()
        big += len(got) > 20
    assert big >= 10


def slow_bucket_order(label, clear, table, seeds):
    """Dial's algorithm with unlinking, slowly: buckets as Python lists, a node pushed
    (and, at a shorter distance, moved) to the front of its distance's bucket, the
    neighbours offered in move order (north, south, east, west, then NE, NW, SE, SW),
    the first entry of the least bucket settled next. Returns the settle order, each
    node's distance and parent, and the pushes made."""
    rows, cols = label.shape
    moves = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    dist, parent, buckets, done, order, pushes = {}, {}, {}, set(), [], 0
    for x, d in seeds:
        dist[x], parent[x] = d, -1
        buckets.setdefault(d, []).insert(0, x)
        pushes += 1
    while any(buckets.values()):
        x = buckets[min(key for key, b in buckets.items() if b)].pop(0)
        done.add(x)
        order.append(x)
        r, c = divmod(x, cols)
        for dr, dc in moves:
            rr, cc = r + dr, c + dc
            y = rr * cols + cc
            if not (0 <= rr < rows and 0 <= cc < cols) or not label[rr, cc] or y in done:
                continue
            diag = dr != 0 and dc != 0
            if diag and not (label[r, cc] and label[rr, c]):
                continue
            base = DIAG if diag else ORTH
            nd = dist[x] + base + base * int(cell_cost(clear, y, table)) // 100
            if nd >= dist.get(y, 1 << 60):
                continue
            if y in dist:
                buckets[dist[y]].remove(y)
            dist[y], parent[y] = nd, x
            buckets.setdefault(nd, []).insert(0, y)
            pushes += 1
    return order, dist, parent, pushes


def test_graph_search_settles_ties_as_the_slow_bucket_queue():
    # Ties settle last-in first: the planners' choices among equally distant goals hang
    # on the order, so it is pinned, with every distance and parent, from three seeds at
    # their own distances.
    rng = np.random.default_rng(61)
    table = cost_table(0.0, 3.0, 4.0, 0.1)
    moved = 0
    for case in range(12):
        shape = (int(rng.integers(20, 40)), int(rng.integers(20, 40)))
        codes = rng.choice([U, F, O], size=shape, p=[0.05, 0.85, 0.1]).astype(np.uint8)
        m, label = fine_labels(codes, 0.0, 3.0, table)
        cells = np.flatnonzero(label > 0)
        seeds = [(int(x), int(d)) for x, d in zip(rng.choice(cells, 3, replace=False), rng.integers(0, 250, 3))]
        order_ref, dist_ref, parent_ref, pushes = slow_bucket_order(label.reshape(shape), m.clear, table, seeds)
        sb, order = buffers(label.size, case + 1)
        n = graph_dijkstra(plan_graph(*shape, 1, label), np.array([x for x, _ in seeds]),
                           np.array([d for _, d in seeds], np.int64), 3, sb, order)
        assert order[:n].tolist() == order_ref, case
        assert [int(sb.dist[x]) for x in order_ref] == [dist_ref[x] for x in order_ref]
        assert [int(sb.parent[x]) for x in order_ref] == [parent_ref[x] for x in order_ref]
        moved += pushes > len(order_ref)
    assert moved >= 6  # nodes reached again at a shorter distance, moved between buckets


@pytest.mark.parametrize("k", [2, 4, 6])
def test_block_graph_search_settles_exactly_the_start_component(k):
    # k > 1: the nodes settled are those joined to the start's (``Graph.components``);
    # each one's parent is settled before it and costs at least a block step less.
    rng = np.random.default_rng(40 + k)
    for _ in range(8):
        codes = rng.choice([U, F, O], size=(30, 34), p=[0.1, 0.8, 0.1]).astype(np.uint8)
        g = Graph(codes, k, lethal=1.0, cap=3.0)
        roots = g.components()
        start = next(iter(roots))
        sb, order = buffers(MAX_COMPONENTS * g.brows * g.bcols)
        n = graph_dijkstra(g.g, np.array([start]), np.zeros(1, np.int64), 1, sb, order)
        dist, parent = sb.dist, sb.parent
        settled = set(order[:n].tolist())
        assert settled == {x for x, root in roots.items() if root == roots[start]}
        rank = {x: j for j, x in enumerate(order[:n].tolist())}
        for x in settled - {start}:
            assert rank[parent[x]] < rank[x] and dist[x] - dist[parent[x]] >= ORTH * k


def test_corridor_astar_with_the_whole_grid_is_optimal():
    rng = np.random.default_rng(8)
    table = cost_table(1.0, 3.0, 4.0, 0.1)
    for case in range(20):
        codes = rng.choice([U, F, O], size=(12, 15), p=[0.1, 0.82, 0.08]).astype(np.uint8)
        m, label = fine_labels(codes, 1.0, 3.0, table)
        lab = label.reshape(codes.shape)
        cells = [tuple(int(v) for v in x) for x in np.argwhere(lab > 0)]
        if len(cells) < 2:
            continue
        start, goal = cells[0], cells[-1]
        ref = slow_dijkstra(lab, m.clear, table, start)
        mark = np.ones(label.size, np.int64)  # every node in the corridor
        sb, _ = buffers(label.size, case + 1)
        ok = corridor_astar(m, plan_graph(12, 15, 1, label), Start(start[0], start[1], -1, 0.0), mark, 1,
                            goal[0] * 15 + goal[1], sb)
        assert ok == (goal in ref)
        if ok:
            assert sb.dist[goal[0] * 15 + goal[1]] == ref[goal]


@pytest.mark.parametrize("k", [3, 5])
def test_corridor_along_a_graph_path_always_holds_a_fine_path(k):
    # Mark the nodes of the blocks around each block of the graph path (as the planner
    # does) and search the fine grid inside: the goal is always reached.
    rng = np.random.default_rng(70 + k)
    for case in range(15):
        codes = rng.choice([U, F, O], size=(31, 37), p=[0.08, 0.8, 0.12]).astype(np.uint8)
        g = Graph(codes, k, lethal=1.0, cap=3.0)
        lab = g.labels()
        cells = [tuple(int(v) for v in x) for x in np.argwhere(lab > 0)]
        if len(cells) < 2:
            continue
        start = cells[rng.integers(len(cells))]
        snode = node_of(start[0] * g.cols + start[1], k, g.cols, g.bcols, g.label)
        sb, order = buffers(MAX_COMPONENTS * g.brows * g.bcols)
        n = graph_dijkstra(g.g, np.array([snode]), np.zeros(1, np.int64), 1, sb, order)
        reach = set(order[:n].tolist())
        goals = [x for x in cells if node_of(x[0] * g.cols + x[1], k, g.cols, g.bcols, g.label) in reach]
        goal = goals[rng.integers(len(goals))]
        mark = np.zeros(MAX_COMPONENTS * g.brows * g.bcols, np.int64)
        x = node_of(goal[0] * g.cols + goal[1], k, g.cols, g.bcols, g.label)
        while x >= 0:
            br, bc = divmod(x // MAX_COMPONENTS, g.bcols)
            for rr in range(br - 1, br + 2):
                for cc in range(bc - 1, bc + 2):
                    if 0 <= rr < g.brows and 0 <= cc < g.bcols:
                        mark[(rr * g.bcols + cc) * MAX_COMPONENTS:(rr * g.bcols + cc + 1) * MAX_COMPONENTS] = 7
            x = sb.parent[x]
        fb, _ = buffers(g.rows * g.cols)
        assert corridor_astar(g.m, g.g, Start(start[0], start[1], -1, 0.0), mark, 7, goal[0] * g.cols + goal[1],
                              fb), case


def test_escape_from_a_lethal_cell_by_hand():
    # 9 x 12 cells, a wall along row 0, lethal 3 cells, no inflation. Row r's cells are
    # r - 1/2 cells from the wall's squares; the edges count as walls too. Traversable
    # (clear >= 3): rows 4..5 (r - 1/2 >= 3, 8 - r + 1/2 >= 3), cols 3..8. The robot at
    # (1, 5) is 1/2 cell from the wall: it may cross cells at least that clear (every
    # free cell) within 4 cells (Chebyshev) of it, and stops at traversable cells:
    # (4, 5) 3 steps up (300); (4, 4), (4, 6) two steps and a diagonal (341); (4, 3),
    # (4, 7) one step and two diagonals (382).
    rows, cols = 9, 12
    codes = np.full((rows, cols), F, np.uint8)
    codes[0, :] = O
    m, label = fine_labels(codes, 3.0, 4.0)
    lab = label.reshape(rows, cols)
    assert m.clear[1 * cols + 5] == 0.5
    assert lab[4:6, 3:9].all() and lab.sum() == 12
    g = plan_graph(rows, cols, 1, label)
    sb, _ = buffers(rows * cols)
    seeds, seed_dist = np.zeros(100, np.int64), np.zeros(100, np.int64)
    n = escape(m, g, Start(1, 5, 4, 0.5), sb, seeds, seed_dist)
    got = {divmod(int(s), cols): int(d) for s, d in zip(seeds[:n], seed_dist[:n])}
    assert got[(4, 5)] == 300 and got[(4, 4)] == got[(4, 6)] == 341 and got[(4, 3)] == got[(4, 7)] == 382
    assert len(got) == n and all(lab[x] for x in got)  # each seed once, all traversable
    # within 1 cell of the robot nothing is traversable: no seed
    assert escape(m, g, Start(1, 5, 1, 0.5), sb._replace(stamp=2), seeds, seed_dist) == 0
    # nor when the cells it may cross must keep 1.6 cells: rows 1 and 2 (0.5, 1.5) do
    # not, and row 3 is not next to it
    assert escape(m, g, Start(1, 5, 4, 1.6), sb._replace(stamp=3), seeds, seed_dist) == 0


def test_moves_never_cut_a_corner():
    # Moves 0..3 along the axes, 4..7 diagonal; diagonal j passes between the axis
    # moves sides[j] (the cells (r + dr, c) and (r, c + dc)) and needs both open; an
    # axis move needs nothing of the others.
    sides = {4: (0, 2), 5: (0, 3), 6: (1, 2), 7: (1, 3)}
    cols = 10
    for j, (a, b) in sides.items():
        rr, cc = divmod(neighbour(5, 5, j, 10, cols), cols)
        assert neighbour(5, 5, a, 10, cols) == rr * cols + 5 and neighbour(5, 5, b, 10, cols) == 5 * cols + cc
    for open_ in range(16):
        for j in range(4):
            assert corner_free(open_, j)
        for j, (a, b) in sides.items():
            assert corner_free(open_, j) == bool((open_ >> a) & (open_ >> b) & 1), (open_, j)
    assert corner_free(0b0101, 4) and not corner_free(0b0001, 4)  # NE with N and E open; with N alone
    assert neighbour(0, 9, 4, 10, 10) == -1 and neighbour(0, 9, 0, 10, 10) == 19  # the grid's edge
