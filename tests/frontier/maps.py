"""Tiny hand-made maps for the frontier tests: robot-map codes to the simulator's bit
planes, literal worlds, and the planners' scratch buffers.

Code arrays are written with row 0 first (row 0 is the lowest y, as in every grid of
the project), so a literal's line k is row k.
"""

import numpy as np

from toolkit.frontier.constants import MAX_COMPONENTS
from toolkit.frontier.search import buffers as search_buffers
from toolkit.frontier.state import SEARCH_FIELDS, EnvMaps, MapView, PlanGraph, SearchBuffers
from toolkit.sim.bits import plane_words, tile_index, unpack_plane
from toolkit.sim.constants import MAP_FREE, MAP_OCCUPIED, MAP_UNKNOWN
from toolkit.worldgen.world import World

U, F, O = MAP_UNKNOWN, MAP_FREE, MAP_OCCUPIED

#: Footprint of radius 0.35 + 0.1 m at 0.5 m cells (checked in test_grid): 3 x 3.
FOOT3_DR = np.array([-1, -1, -1, 0, 0, 0, 1, 1, 1], np.int64)
FOOT3_DC = np.array([-1, 0, 1, -1, 0, 1, -1, 0, 1], np.int64)
#: A point robot (footprint = its own cell), for maps whose distances are easy by hand.
FOOT1_DR = np.zeros(1, np.int64)
FOOT1_DC = np.zeros(1, np.int64)


def set_bits(mask: np.ndarray) -> np.ndarray:
    """uint64 tile plane with the cells of the bool (rows, cols) ``mask`` set, bit by
    bit through ``tile_index`` (and checked against ``unpack_plane``)."""
    rows, cols = mask.shape
    tcols = (cols + 7) >> 3
    plane = np.zeros(plane_words(rows, cols), np.uint64)
    for r, c in zip(*np.nonzero(mask)):
        word, bit = tile_index(int(r), int(c), tcols)
        plane[word] |= np.uint64(bit)
    assert np.array_equal(unpack_plane(plane, rows, cols), mask)
    return plane


def robot_planes(codes) -> tuple[np.ndarray, np.ndarray]:
    """(known, occupied) planes of a robot map given as U/F/O codes."""
    codes = np.asarray(codes, np.uint8)
    return set_bits(codes != U), set_bits(codes == O)


def world_from_rows(rows_art: list[str], start, name="w") -> World:
    """A 0.5 m World from ASCII art ('#' wall, '.' free), line k = row k."""
    g = np.array([[1 if ch == "#" else 0 for ch in line] for line in rows_art], np.uint8)
    return World(g, 0.5, (0.0, 0.0), start, name=name)


#: Ground truth for maps the robot plans on itself (robot-map mode never reads it).
NO_GT = np.zeros(1, np.uint8)


def map_view(known, occ, searched, clear, rows, cols, lethal=0.0, table=None, res=0.5) -> MapView:
    """The ``MapView`` of a hand-made robot map with its origin at (0, 0); ``table``
    None: no inflation (every cost 0)."""
    table = np.zeros(1, np.int64) if table is None else table
    return MapView(False, NO_GT, 0, rows, cols, float(res), 0.0, 0.0, known, occ, searched, clear, float(lethal), table)


def plan_graph(rows, cols, k, label=None) -> PlanGraph:
    """A ``PlanGraph`` of a rows x cols grid in blocks of k: labels ``label`` (default
    zeros), no components, joins or candidates yet."""
    bcols, brows = -(-cols // k), -(-rows // k)
    nb = bcols * brows
    label = np.zeros(rows * cols, np.uint8) if label is None else label
    return PlanGraph(rows, cols, k, brows, bcols, label, np.zeros(nb, np.uint8),
                     np.zeros(MAX_COMPONENTS * nb, np.uint8), np.zeros(nb, np.uint16), np.zeros(nb, np.uint16),
                     np.full(2 * MAX_COMPONENTS * nb, -1, np.int32), np.zeros(2 * nb, np.uint16))


def env_maps(rows, cols, k) -> EnvMaps:
    """``EnvMaps`` of one env on a rows x cols grid in blocks of k, sized as
    ``tables.allocate`` sizes them (before ``planner.reset_env``)."""
    cells, words = rows * cols, plane_words(rows, cols)
    nb = -(-cols // k) * -(-rows // k)
    return EnvMaps(
        clear=np.zeros((1, cells), np.float32), seen_occ=np.zeros((1, words), np.uint64),
        seen_known=np.zeros((1, words), np.uint64), seen_searched=np.zeros((1, words), np.uint64),
        label=np.zeros((1, cells), np.uint8), ncomp=np.zeros((1, nb), np.uint8), mask_e=np.zeros((1, nb), np.uint16),
        mask_n=np.zeros((1, nb), np.uint16), ncost=np.zeros((1, MAX_COMPONENTS * nb), np.uint8),
        cand=np.full((1, 2 * MAX_COMPONENTS * nb), -1, np.int32), ucount=np.zeros((1, 2 * nb), np.uint16),
        dirty=np.zeros((1, nb), np.uint8), dirty_list=np.zeros((1, nb), np.int32), dirty_n=np.zeros(1, np.int64),
        fresh=np.ones(1, bool))


def env_graph(em: EnvMaps, rows, cols, k) -> PlanGraph:
    """The ``PlanGraph`` over env 0's rows of ``em`` (as ``planner.env_views`` makes it)."""
    return PlanGraph(rows, cols, k, -(-rows // k), -(-cols // k), em.label[0], em.ncomp[0], em.ncost[0], em.mask_e[0],
                     em.mask_n[0], em.cand[0], em.ucount[0])


def buffers(cells: int, stamp: int = 1) -> tuple[SearchBuffers, np.ndarray]:
    """The ``SearchBuffers`` of a search over ``cells`` entries, filled with -1 as the
    policy allocates them, at ``stamp``, and an ``order`` array for the graph search."""
    rows = np.full((SEARCH_FIELDS, cells), -1, np.int32)
    return search_buffers(rows, stamp), rows[6]


def clear_of(obstacles: np.ndarray, cap: float) -> np.ndarray:
    """float32 (rows * cols,) ``costmap`` clearance of a bool obstacle mask, by stamping
    every obstacle cell into the grid-edge distances."""
    from toolkit.frontier.costmap import reset_clearance, stamp, stamp_offsets

    rows, cols = obstacles.shape
    clear = np.zeros(rows * cols, np.float32)
    reset_clearance(clear, rows, cols, cap)
    dr, dc, d = stamp_offsets(cap)
    for r, c in zip(*np.nonzero(obstacles)):
        stamp(clear, rows, cols, int(r), int(c), dr, dc, d)
    return clear


def slow_clear(obstacles: np.ndarray, cap: float) -> np.ndarray:
    """The same from its definition: min over obstacle squares and the outside of the
    grid of the distance from the cell centre, in cells, capped."""
    rows, cols = obstacles.shape
    out = np.zeros((rows, cols))
    occ = [(int(r), int(c)) for r, c in zip(*np.nonzero(obstacles))]
    for r in range(rows):
        for c in range(cols):
            best = min(r, c, rows - 1 - r, cols - 1 - c) + 0.5
            for orr, occ_c in occ:
                best = min(best, float(np.hypot(max(abs(r - orr) - 0.5, 0.0), max(abs(c - occ_c) - 0.5, 0.0))))
            out[r, c] = min(best, cap)
    return out.ravel()
