"""Rasterising: painting rectangles onto cells and drawing a layout as a grid."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import FREE, GRID_DTYPE, MAX_GRID_CELLS_PER_SIDE, OCCUPIED
from toolkit.worldgen.subt.constants import EPS, JERSEY_BARRIER_SIZE_M, MARGIN_M
from toolkit.worldgen.subt.layout import Layout
from toolkit.worldgen.subt.sdf import Include
from toolkit.worldgen.subt.shapes import Rect


def paint(mask: np.ndarray, rect: Rect, origin: tuple[float, float], res: float, offset: tuple[int, int] = (0, 0)) -> None:
    """Set ``mask`` True on cells whose centre lies strictly inside ``rect``. ``offset``:
    (row, col) of ``mask[0, 0]`` in the full grid."""
    pts = rect.corners()
    ox = origin[0] + offset[1] * res
    oy = origin[1] + offset[0] * res
    c0 = max(int(math.floor((pts[:, 0].min() - ox) / res)), 0)
    c1 = min(int(math.ceil((pts[:, 0].max() - ox) / res)) + 1, mask.shape[1])
    r0 = max(int(math.floor((pts[:, 1].min() - oy) / res)), 0)
    r1 = min(int(math.ceil((pts[:, 1].max() - oy) / res)) + 1, mask.shape[0])
    if c0 >= c1 or r0 >= r1:
        return
    dx = ox + (np.arange(c0, c1) + 0.5) * res - rect.cx
    dy = oy + (np.arange(r0, r1) + 0.5) * res - rect.cy
    a = dx[None, :] * rect.ux + dy[:, None] * rect.uy
    b = -dx[None, :] * rect.uy + dy[:, None] * rect.ux
    mask[r0:r1, c0:c1] |= (np.abs(a) < rect.hu - EPS) & (np.abs(b) < rect.hv - EPS)


def bbox_cells(
    rects: Iterable[Rect], origin: tuple[float, float], res: float, shape: tuple[int, int]
) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1): the cells under the rectangles, one cell of slack, clipped to the grid."""
    pts = np.concatenate([r.corners() for r in rects])
    c0 = max(int(math.floor((pts[:, 0].min() - origin[0]) / res)) - 1, 0)
    c1 = min(int(math.ceil((pts[:, 0].max() - origin[0]) / res)) + 1, shape[1])
    r0 = max(int(math.floor((pts[:, 1].min() - origin[1]) / res)) - 1, 0)
    r1 = min(int(math.ceil((pts[:, 1].max() - origin[1]) / res)) + 1, shape[0])
    return r0, r1, c0, c1


def _frame(layout: Layout, res: float) -> tuple[tuple[float, float], tuple[int, int]]:
    pts = np.concatenate(
        [r.corners() for t in layout.tiles for r in [t.extent, *t.rects]] + [np.array([t.pose[:2] for t in layout.tiles])]
    )
    lo = pts.min(axis=0) - MARGIN_M
    hi = pts.max(axis=0) + MARGIN_M
    origin = (math.floor(lo[0] / res) * res, math.floor(lo[1] / res) * res)
    shape = (int(math.ceil((hi[1] - origin[1]) / res)), int(math.ceil((hi[0] - origin[0]) / res)))
    return origin, shape


def _barrier_rect(inc: Include) -> Rect:
    length, width = JERSEY_BARRIER_SIZE_M
    return Rect(inc.x, inc.y, math.cos(inc.yaw), math.sin(inc.yaw), length / 2, width / 2)


def rasterise(layout: Layout, res: float, source: str = "<sdf>") -> tuple[np.ndarray, tuple[float, float]]:
    """Draw a layout: (uint8 grid (H, W), origin). Free = any tile's free rectangles, less
    the seams, plus every carve; Jersey barriers are occupied; everything else is wall."""
    origin, shape = _frame(layout, res)
    if max(shape) > MAX_GRID_CELLS_PER_SIDE:
        raise AutosearchError(
            f"SubT world {source!r} at {res:g} m per cell needs a {shape[0]}x{shape[1]} grid, over the limit of "
            f"{MAX_GRID_CELLS_PER_SIDE} cells per side; use a coarser --resolution"
        )
    free = np.zeros(shape, dtype=bool)
    for t in layout.tiles:
        for r in t.free:
            paint(free, r, origin, res)
    wall = np.zeros(shape, dtype=bool)
    for r in layout.seams:
        paint(wall, r, origin, res)
    free &= ~wall
    for t in layout.tiles:
        for r in t.carves:
            paint(free, r, origin, res)
    wall[:] = False
    for b in layout.barriers:
        paint(wall, _barrier_rect(b), origin, res)
    free &= ~wall
    return np.where(free, FREE, OCCUPIED).astype(GRID_DTYPE), origin
