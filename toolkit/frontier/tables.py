"""The planners' per-world tables (``state.Geometry``), the oracles' fixed maps
(``state.Templates``) and the per-env and per-thread buffers, from a ``BatchSim``'s
worlds and a ``FrontierConfig``."""

from __future__ import annotations

import math

import numpy as np

from toolkit.frontier.blocks import build_graph, label_cells
from toolkit.frontier.candidates import disc_half_widths
from toolkit.frontier.config import FrontierConfig
from toolkit.frontier.constants import MAX_COMPONENTS, ROBOT_MAP
from toolkit.frontier.costmap import cost_table, stamp_grid, stamp_offsets
from toolkit.frontier.state import SEARCH_FIELDS, EnvMaps, Geometry, MapView, PlanGraph, Scratch, Templates
from toolkit.sim.batch import BatchSim


#: Largest block side, cells (a block row plus its neighbours fits a 64-bit mask).
MAX_BLOCK_SIDE = 60


def block_side(plan_resolution: float, res: float) -> int:
    """Cells per side of a planning block: floor(plan_resolution / res), from 1 to
    ``MAX_BLOCK_SIDE``."""
    return min(max(1, int(math.floor(plan_resolution / res + 1e-9))), MAX_BLOCK_SIDE)


def _offsets(parts) -> np.ndarray:
    return np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)


def geometry(sim: BatchSim, config: FrontierConfig) -> Geometry:
    """The per-world planning tables of ``sim``'s worlds."""
    cols = {f: [] for f in ("k", "brows", "bcols", "lethal", "foot", "cap", "reach", "dirty_reach", "recheck",
                            "disc_cells", "min_cost", "black_radius")}
    drs, dcs, ds, tables, foot_tables, hws = [], [], [], [], [], []
    radius = sim.config.robot_radius
    for res, rows, ncols in zip(sim.store.res, sim.store.rows, sim.store.cols):
        res = float(res)
        k = block_side(config.plan_resolution, res)
        lethal = (radius + config.clearance) / res
        foot = radius / res  # where the simulator lets the robot go
        cap = max(config.inflation_radius / res, lethal)
        dr, dc, d = stamp_offsets(cap)
        drs.append(dr)
        dcs.append(dc)
        ds.append(d)
        tables.append(cost_table(lethal, cap, config.cost_scaling_factor, res))
        foot_tables.append(cost_table(foot, cap, config.cost_scaling_factor, res, lethal))  # as long: cap >= lethal
        hw = disc_half_widths(config.utility_radius / (k * res))
        hws.append(hw)
        for f, v in (("k", k), ("brows", -(-int(rows) // k)), ("bcols", -(-int(ncols) // k)), ("lethal", lethal),
                     ("foot", foot), ("cap", cap), ("reach", math.ceil(config.escape_distance / res)),
                     ("dirty_reach", math.ceil(cap)), ("recheck", math.ceil(config.recheck_distance / res)),
                     ("disc_cells", float(2 * hw.sum() + len(hw)) * k * k), ("min_cost", config.min_cost / res),
                     ("black_radius", math.ceil(config.blacklist_radius / res))):
            cols[f].append(v)
    ints = {f: np.array(cols[f], np.int64) for f in ("k", "brows", "bcols", "reach", "dirty_reach", "recheck",
                                                     "black_radius")}
    floats = {f: np.array(cols[f], np.float64) for f in ("lethal", "foot", "cap", "disc_cells", "min_cost")}
    return Geometry(**ints, **floats, st_dr=np.concatenate(drs), st_dc=np.concatenate(dcs),
                    st_d=np.concatenate(ds), st_off=_offsets(drs), table=np.concatenate(tables),
                    tab_off=_offsets(tables), foot_table=np.concatenate(foot_tables), half_widths=np.concatenate(hws),
                    hw_off=_offsets(hws))


def ground_truth_templates(sim: BatchSim, geo: Geometry) -> Templates:
    """The oracles' fixed maps of every world of ``sim`` (``Templates``)."""
    store = sim.store
    cells = (store.rows * store.cols).astype(np.int64)
    blocks = (geo.brows * geo.bcols).astype(np.int64)
    cell_off = np.concatenate([[0], np.cumsum(cells)]).astype(np.int64)
    block_off = np.concatenate([[0], np.cumsum(blocks)]).astype(np.int64)
    clear = np.zeros(cell_off[-1], np.float32)
    label = np.zeros(cell_off[-1], np.uint8)
    mask_e = np.zeros(block_off[-1], np.uint16)
    mask_n = np.zeros(block_off[-1], np.uint16)
    ncost = np.zeros(MAX_COMPONENTS * block_off[-1], np.uint8)
    none = np.zeros(0, np.uint64)
    for w in range(len(cells)):
        rows, ncols, off, k = int(store.rows[w]), int(store.cols[w]), int(store.offset[w]), int(geo.k[w])
        c = clear[cell_off[w]:cell_off[w + 1]]
        a, b = geo.st_off[w], geo.st_off[w + 1]
        stamp_grid(store.grids, off, rows, ncols, c, geo.cap[w], geo.st_dr[a:b], geo.st_dc[a:b], geo.st_d[a:b])
        m = MapView(True, store.grids, off, rows, ncols, float(store.res[w]), float(store.origin[w, 0]),
                    float(store.origin[w, 1]), none, none, none, c, float(geo.lethal[w]),
                    geo.table[geo.tab_off[w]:geo.tab_off[w + 1]])
        if k == 1:
            label_cells(m, label[cell_off[w]:cell_off[w + 1]])
            continue
        b0, b1 = block_off[w], block_off[w + 1]
        g = PlanGraph(rows, ncols, k, int(geo.brows[w]), int(geo.bcols[w]), label[cell_off[w]:cell_off[w + 1]],
                      np.zeros(blocks[w], np.uint8), ncost[MAX_COMPONENTS * b0:MAX_COMPONENTS * b1], mask_e[b0:b1],
                      mask_n[b0:b1], np.zeros(0, np.int32), np.zeros(0, np.uint16))
        build_graph(m, g, np.zeros(k * k, np.int64))
    return Templates(clear, label, cell_off, mask_e, mask_n, ncost, block_off)


def allocate(sim: BatchSim, geo: Geometry, mode: int, threads: int) -> tuple[EnvMaps, Scratch]:
    """The per-env maps and per-thread buffers, each sized for the largest world that
    needs it (see ``EnvMaps``, ``Scratch``)."""
    n = sim.num_envs
    cells = (sim.store.rows * sim.store.cols).astype(np.int64)
    words = (((sim.store.rows + 7) >> 3) * ((sim.store.cols + 7) >> 3)).astype(np.int64)
    blocks = (geo.brows * geo.bcols).astype(np.int64)
    fine = geo.k > 1
    robot = np.full(len(cells), mode == ROBOT_MAP)

    def most(values, mask):
        return int(values[mask].max()) if mask.any() else 0

    c_all = most(cells, robot)
    b_fine, w_seen = most(blocks, fine), most(words, fine | robot)
    maps = EnvMaps(
        clear=np.zeros((n, c_all), np.float32), seen_occ=np.zeros((n, most(words, robot)), np.uint64),
        seen_known=np.zeros((n, w_seen), np.uint64), seen_searched=np.zeros((n, w_seen), np.uint64),
        label=np.zeros((n, c_all), np.uint8), ncomp=np.zeros((n, most(blocks, fine & robot)), np.uint8),
        mask_e=np.zeros((n, most(blocks, fine & robot)), np.uint16),
        mask_n=np.zeros((n, most(blocks, fine & robot)), np.uint16),
        ncost=np.zeros((n, MAX_COMPONENTS * most(blocks, fine & robot)), np.uint8),
        cand=np.full((n, 2 * MAX_COMPONENTS * b_fine), -1, np.int32), ucount=np.zeros((n, 2 * b_fine), np.uint16),
        dirty=np.zeros((n, b_fine), np.uint8), dirty_list=np.zeros((n, b_fine), np.int32),
        dirty_n=np.zeros(n, np.int64), fresh=np.ones(n, bool))
    nodes = int(np.where(fine, MAX_COMPONENTS * blocks, cells).max())
    window = int(((2 * geo.reach + 1) ** 2).max())
    scratch = Scratch(
        fine=np.full((threads, SEARCH_FIELDS, int(cells.max())), -1, np.int32),
        graph=np.full((threads, SEARCH_FIELDS, nodes), -1, np.int32),
        mark=np.full((threads, nodes), -1, np.int64),
        stack=np.zeros((threads, int((geo.k ** 2).max())), np.int64),
        rowbuf=np.zeros((threads, 3, int(geo.k.max()) + 2), np.uint64), seeds=np.zeros((threads, 2, window), np.int64),
        stamps=np.zeros(threads, np.int64),
        flabel=np.zeros((threads, int(cells.max())), np.uint8), fncomp=np.zeros((threads, b_fine), np.uint8),
        fmask_e=np.zeros((threads, b_fine), np.uint16), fmask_n=np.zeros((threads, b_fine), np.uint16),
        fncost=np.zeros((threads, MAX_COMPONENTS * b_fine), np.uint8),
        fcand=np.full((threads, 2 * MAX_COMPONENTS * b_fine), -1, np.int32),
        fucount=np.zeros((threads, 2 * b_fine), np.uint16),
        planes=np.zeros((threads, 4, most(words, ~fine)), np.uint64))
    return maps, scratch
