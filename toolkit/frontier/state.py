"""The planners' arrays, grouped: per-world tables, the oracles' fixed maps, per-env
maps and state, per-thread buffers. Batch axis first; written in place by the kernels
of ``planner``; built by ``tables``."""

from typing import NamedTuple

import numpy as np


class Geometry(NamedTuple):
    """Per-world planning tables (W worlds, any resolutions); lengths in cells."""

    k: np.ndarray
    """int64 (W,): block side (1: the grid is the planning graph)."""
    brows: np.ndarray
    """int64 (W,): block rows."""
    bcols: np.ndarray
    """int64 (W,): block columns."""
    lethal: np.ndarray
    """float64 (W,): lethal clearance (robot radius + clearance)."""
    cap: np.ndarray
    """float64 (W,): inflation radius (``clear`` is capped there)."""
    reach: np.ndarray
    """int64 (W,): escape search half-width (Chebyshev)."""
    dirty_reach: np.ndarray
    """int64 (W,): blocks this near a new obstacle are rebuilt (the inflation radius)."""
    recheck: np.ndarray
    """int64 (W,): path cells ahead re-checked every step."""
    st_dr: np.ndarray
    """int64: stamp offsets (``costmap.stamp_offsets``), world w's at [st_off[w], st_off[w+1])."""
    st_dc: np.ndarray
    """int64: likewise."""
    st_d: np.ndarray
    """float32: likewise, the distances."""
    st_off: np.ndarray
    """int64 (W + 1,)."""
    table: np.ndarray
    """int64: inflation cost tables (``costmap.cost_table``), world w's at [tab_off[w], tab_off[w+1])."""
    tab_off: np.ndarray
    """int64 (W + 1,)."""
    half_widths: np.ndarray
    """int64: utility-disc half widths in blocks, world w's at [hw_off[w], hw_off[w+1])."""
    hw_off: np.ndarray
    """int64 (W + 1,)."""
    disc_cells: np.ndarray
    """float64 (W,): cells in world w's utility disc (its blocks times k²)."""
    min_cost: np.ndarray
    """float64 (W,): ``min_cost``."""
    black_radius: np.ndarray
    """int64 (W,): ``blacklist_radius``."""


class Templates(NamedTuple):
    """The oracles' fixed maps of every world, flat (empty for the robot-map methods):
    cells of world w at [cell_off[w], cell_off[w+1]), blocks at [block_off[w], ...),
    nodes at MAX_COMPONENTS times that."""

    clear: np.ndarray
    """float32: ground-truth clearance (``costmap``)."""
    label: np.ndarray
    """uint8: ground-truth labels (``blocks``)."""
    cell_off: np.ndarray
    """int64 (W + 1,)."""
    mask_e: np.ndarray
    """uint16."""
    mask_n: np.ndarray
    """uint16."""
    ncost: np.ndarray
    """uint8, per node."""
    block_off: np.ndarray
    """int64 (W + 1,)."""


class EnvMaps(NamedTuple):
    """Per-env maps kept across steps (N rows, each sized for the largest world that
    needs it; zero columns where no world does)."""

    clear: np.ndarray
    """float32 (N, cells): robot-map clearance, updated every step."""
    seen_occ: np.ndarray
    """uint64 (N, words): obstacles already stamped."""
    seen_known: np.ndarray
    """uint64 (N, words): LiDAR map as last turned into dirty blocks (k > 1)."""
    seen_searched: np.ndarray
    """uint64 (N, words): searched layer, likewise."""
    label: np.ndarray
    """uint8 (N, cells): labels (robot map, k > 1)."""
    ncomp: np.ndarray
    """uint8 (N, blocks)."""
    mask_e: np.ndarray
    """uint16 (N, blocks)."""
    mask_n: np.ndarray
    """uint16 (N, blocks)."""
    ncost: np.ndarray
    """uint8 (N, nodes)."""
    cand: np.ndarray
    """int32 (N, 2 nodes): candidates (k > 1)."""
    ucount: np.ndarray
    """uint16 (N, 2 blocks): utility counts (k > 1)."""
    dirty: np.ndarray
    """uint8 (N, blocks): on the dirty list."""
    dirty_list: np.ndarray
    """int32 (N, blocks)."""
    dirty_n: np.ndarray
    """int64 (N,)."""
    fresh: np.ndarray
    """bool (N,): a new episode; the maps are reset at its first step."""


class Scratch(NamedTuple):
    """Planning buffers per numba thread."""

    fine: np.ndarray
    """int64 (threads, 6, cells): g, parent, seen, done, nxt, prv of the fine searches."""
    graph: np.ndarray
    """int64 (threads, 7, nodes): dist, parent, order, seen, done, nxt, prv of the graph search."""
    mark: np.ndarray
    """int64 (threads, nodes): corridor marks."""
    label: np.ndarray
    """uint8 (threads, cells): labels rebuilt at each plan (robot map, k = 1)."""
    stack: np.ndarray
    """int64 (threads, k²): component flood fill."""
    rowbuf: np.ndarray
    """uint64 (threads, 3, k + 2): block rows as bit masks."""
    seeds: np.ndarray
    """int64 (threads, 2, escape window cells): seed nodes and distances."""
    stamps: np.ndarray
    """int64 (threads,)."""


class PlannerState(NamedTuple):
    """Per-env planner state (N envs), written in place by ``frontier_actions``."""

    alpha: np.ndarray
    """float64 (N,): this episode's alpha."""
    waypoint: np.ndarray
    """int64 (N,): flat cell of the current waypoint, -1 for none."""
    path: np.ndarray
    """int64 (N, path_cap): flat cells from the robot's cell to the waypoint."""
    path_len: np.ndarray
    """int64 (N,)."""
    path_pos: np.ndarray
    """int64 (N,): index of the path cell the robot is at."""
    n_escape: np.ndarray
    """int64 (N,): leading path cells that are an escape (not traversable when planned)."""
    escape_need: np.ndarray
    """float64 (N,): clearance (cells) those cells had to keep."""
    since_plan: np.ndarray
    """int64 (N,): steps since the last plan."""
    deadline: np.ndarray
    """int64 (N,): steps left to reach the waypoint before it is blacklisted."""
    black: np.ndarray
    """int64 (N, blacklist_size): blacklisted waypoints (a ring)."""
    n_black: np.ndarray
    """int64 (N,)."""
    black_next: np.ndarray
    """int64 (N,): next ring slot."""
    exhausted: np.ndarray
    """bool (N,): no candidate was left; the robot stops."""
    decisions: np.ndarray
    """int64 (N,): planning decisions this episode."""
    stats: np.ndarray
    """float64 (N, 4): last decision's candidates, d, u, path length (cells)."""
