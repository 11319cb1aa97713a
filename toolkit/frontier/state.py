"""The planners' arrays and settings, grouped as the kernels take them.

Two kinds of group. Made once in Python, batch axis first: the settings (``Params``),
the per-world tables (``Geometry``), the oracles' fixed maps (``Templates``), the per-env
maps and state (``EnvMaps``, ``PlannerState``) and the per-thread buffers (``Scratch``),
built by ``tables`` and ``policy``. Made by a kernel for the kernels it calls, from one
env's rows of those and of the simulator's groups: its map (``MapView``), its planning
graph (``PlanGraph``), a search's buffers (``SearchBuffers``), where a plan starts
(``Start``) and the terms of a choice (``Choice``). What one function needs travels as
one argument.

The seam with numba. A named tuple is immutable and passed by value: a kernel cannot
assign a field (``view.rows = 3`` does not compile), and a scalar field is a copy
that stays fixed for the view's life, so whatever a kernel updates lives in an array
(a count per env is an (N,) array with the env's index beside it: ``EnvMaps.dirty_n``
and ``i``). Its array fields are the caller's arrays, not copies: writes through
them (``graph.label[k] = 0``) reach the caller, which is how the kernels here hand
back most of their results. A view is made inside the function that uses it, never in the
body of a ``prange`` loop: numba 0.68 drops writes made through a named tuple's
fields there, so ``planner.frontier_actions``'s loop only calls ``act_env``.
``tests/frontier/test_state.py`` checks both sides of the seam.

Its cost: under numba 0.68 a group passed to a function that is not inlined, or an
array field read inside a loop, takes a reference count per array at every call or
turn. So kernels read the fields they loop over into locals first, kernels that work
block by block take the list of blocks rather than being called per block, and the
small helpers that loops call are inlined or take plain arrays.
"""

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
    foot: np.ndarray
    """float64 (W,): the robot's own footprint (its radius): where the simulator lets it
    go, the lethal clearance of a plan retried when none was found at ``lethal``."""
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
    foot_table: np.ndarray
    """int64: the retried plans' cost tables (``costmap.cost_table`` from the footprint,
    cells nearer a wall than ``lethal`` dear), at the same offsets as ``table``."""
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
    """uint64 (N, words): LiDAR map as last turned into dirty blocks (k > 1) or labels
    (k = 1, robot map)."""
    seen_searched: np.ndarray
    """uint64 (N, words): searched layer, likewise."""
    label: np.ndarray
    """uint8 (N, cells): labels (robot map)."""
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
    """int32 (threads, ``SEARCH_FIELDS``, cells): the fine searches' ``SearchBuffers``."""
    graph: np.ndarray
    """int32 (threads, ``SEARCH_FIELDS``, nodes): the graph search's ``SearchBuffers``, its
    settle order in row 6."""
    mark: np.ndarray
    """int64 (threads, nodes): corridor marks."""
    stack: np.ndarray
    """int64 (threads, k²): component flood fill."""
    rowbuf: np.ndarray
    """uint64 (threads, 3, k + 2): block rows as bit masks."""
    seeds: np.ndarray
    """int64 (threads, 2, escape window cells): seed nodes and distances."""
    stamps: np.ndarray
    """int64 (threads,): the last stamp of each thread's searches (``planner.new_stamp``)."""
    flabel: np.ndarray
    """uint8 (threads, cells): labels of a retried plan's graph (``planner.plan_footprint``)."""
    fncomp: np.ndarray
    """uint8 (threads, blocks)."""
    fmask_e: np.ndarray
    """uint16 (threads, blocks)."""
    fmask_n: np.ndarray
    """uint16 (threads, blocks)."""
    fncost: np.ndarray
    """uint8 (threads, nodes)."""
    fcand: np.ndarray
    """int32 (threads, 2 nodes)."""
    fucount: np.ndarray
    planes: np.ndarray
    """uint64 (threads, 4, words): a k = 1 choice's tile planes (the grid's cells, the
    candidates, two of work: ``candidates.choose``)."""
    """uint16 (threads, 2 blocks)."""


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
    path_need: np.ndarray
    """float64 (N,): clearance (cells) the rest of the path had to keep (``lethal``, or
    the footprint for a retried plan's path)."""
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
    """bool (N,): no candidate was reachable, even at the robot's footprint and after a
    recovery turn; the robot stops."""
    recover: np.ndarray
    """int64 (N,): steps of the recovery turn left: a plan found no candidate, so the
    robot turns once round in place (the LiDAR maps what lies about it) and plans again."""
    recovered: np.ndarray
    """bool (N,): a recovery turn was made since the last plan that found a goal."""
    map_complete: np.ndarray
    """bool (N,): exhausted with no frontier of the method's kind left in reach (map
    frontier's paper rule)."""
    forced: np.ndarray
    """int64 (N,): the waypoint cell the next plan takes where the search reaches it
    (a learned selector's choice, ``toolkit.frontier.decision``), then -1; -1: the
    planner chooses. One set makes the env plan at its next step."""
    decisions: np.ndarray
    """int64 (N,): planning decisions this episode."""
    stats: np.ndarray
    """float64 (N, 4): last decision's candidates, d, u, path length (cells)."""


class Params(NamedTuple):
    """The planner's settings, fixed for a policy's life (``FrontierConfig`` and the
    simulator's limits; SI units)."""

    method: int
    """``CAMERA`` or ``MAP``: which frontier the planner goes for."""
    mode: int
    """``ROBOT_MAP`` or ``GROUND_TRUTH`` (the oracles)."""
    replan: float
    """Replan at least every this many steps."""
    reach: float
    """A waypoint counts as reached within this distance, m."""
    lookahead: float
    """Path-following lookahead, m."""
    turn: float
    """Heading error above which the robot turns in place, rad."""
    v_max: float
    w_max: float
    dt: float
    deadline_speed: float
    """Fraction of v_max at which a waypoint's path must be driven ..."""
    deadline_slack: float
    """... plus this many steps, or it is blacklisted."""
    radius: float
    """The robot's radius, m."""
    substep: float
    """The simulator's largest sub-step of a move, in cells."""
    margin: float
    """Clearance beyond the radius that the follower's segments keep, m."""
    recovery: bool
    """Turn once round in place before giving up (a planner that drives the robot; a
    guide's, which drives nothing, only plans again)."""


class MapView(NamedTuple):
    """One env's map as the kernels read it: its world's grid and frame, the robot's
    sensed planes (rows of the simulator's ``Planes``) and the costmap over them (the
    ground truth's for the oracles, ``mode_gt``)."""

    mode_gt: bool
    """Cells are free by the ground truth (the oracles), not by the sensed planes."""
    grids: np.ndarray
    """uint8: every world's ground truth (``WorldArrays.grids``)."""
    off: int
    """Start of this world in ``grids``."""
    rows: int
    cols: int
    res: float
    """m per cell."""
    ox: float
    """x of the grid's lower-left corner, m."""
    oy: float
    """y of the grid's lower-left corner, m."""
    known: np.ndarray
    """uint64 (words,): cells the LiDAR has seen (tile plane, ``toolkit.sim.bits``)."""
    occ: np.ndarray
    """uint64 (words,): cells the LiDAR has seen occupied."""
    searched: np.ndarray
    """uint64 (words,): cells the camera has searched."""
    clear: np.ndarray
    """float32 (cells,): clearance (``costmap``)."""
    lethal: float
    """Cells less clear than this are lethal (``Geometry.lethal``)."""
    table: np.ndarray
    """int64: the world's inflation cost table (``costmap.cost_table``)."""


class PlanGraph(NamedTuple):
    """One env's planning graph (``blocks``): the shape of its grid and blocks, and the
    arrays over them (rows of ``EnvMaps``; the oracles' graph from ``Templates``; at
    k = 1 the labels alone, the other arrays unused)."""

    rows: int
    cols: int
    k: int
    """Block side, cells."""
    brows: int
    bcols: int
    label: np.ndarray
    """uint8 (cells,): 1 + component (k > 1), 1 + inflation cost (k = 1), 0 not traversable."""
    ncomp: np.ndarray
    """uint8 (blocks,)."""
    ncost: np.ndarray
    """uint8 (nodes,)."""
    mask_e: np.ndarray
    """uint16 (blocks,)."""
    mask_n: np.ndarray
    """uint16 (blocks,)."""
    cand: np.ndarray
    """int32 (2 nodes,)."""
    ucount: np.ndarray
    """uint16 (2 blocks,)."""


class SearchBuffers(NamedTuple):
    """One search's buffers (a thread's, reused by every search without clearing:
    ``search``) and the stamp that marks its entries: rows of one int32
    (``SEARCH_FIELDS``, n) array (``search.buffers``), each field contiguous."""

    dist: np.ndarray
    """int32 (n,): distance, where ``seen == stamp``."""
    parent: np.ndarray
    """int32 (n,): predecessor, -1 at a start."""
    seen: np.ndarray
    """int32 (n,)."""
    done: np.ndarray
    """int32 (n,): settled where ``done == stamp``."""
    nxt: np.ndarray
    """int32 (n,): bucket lists of the queue."""
    prv: np.ndarray
    """int32 (n,)."""
    stamp: int


#: Rows of a search's buffer array: the six of ``SearchBuffers``, the graph search's
#: settle order, one unused.
SEARCH_FIELDS = 8


class Start(NamedTuple):
    """Where a plan starts: the robot's cell, and the window about it that an escape
    from a lethal cell may cross (``search.escape_ok``)."""

    r: int
    c: int
    reach: int
    """Half-width of the window (Chebyshev), cells; -1: no escape (the robot's cell
    is traversable)."""
    need: float
    """Clearance (cells) the window's cells must keep."""


class Choice(NamedTuple):
    """The terms of one choice of waypoint (``candidates.choose``)."""

    alpha: float
    """Weight of the cost d against the lack of utility 1 - u."""
    half_widths: np.ndarray
    """int64 (2R + 1,): the utility disc, in blocks (``Geometry.half_widths``)."""
    disc_cells: float
    """Cells in the disc."""
    min_cost: float
    """Candidates nearer than this (hundredths of a cell) are skipped."""
    black: np.ndarray
    """int64: blacklisted waypoints (``PlannerState.black`` row), the first ``n_black``."""
    n_black: int
    black_radius: int
    """Candidates within this many cells (Chebyshev) of one are skipped."""
    planes: np.ndarray
    """uint64 (4, words): scratch tile planes of k = 1 (``Scratch.planes`` row)."""
