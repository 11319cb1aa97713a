"""Placing one tile: its free rectangles, opening carves and openings in the world frame."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from toolkit.worldgen.subt.catalog import TileType
from toolkit.worldgen.subt.constants import AXIAL_TOL_M, BAND_HALF_WIDTH_CAP_M, DOOR_HALF_WIDTH_M, WALL_M
from toolkit.worldgen.subt.sdf import Include
from toolkit.worldgen.subt.shapes import Rect, box_rect, clip


@dataclasses.dataclass
class Opening:
    """An opening of a placed tile, world frame."""

    x: float
    y: float
    z: float
    blocked: bool = False
    matched: bool = False


@dataclasses.dataclass
class PlacedTile:
    """A structural include drawn into the grid: its free rectangles and opening carves."""

    name: str
    type: str
    family: str
    kind: str
    pose: tuple[float, float, float, float]  # x, y, z, yaw
    free: list[Rect]
    carves: list[Rect]
    openings: list[Opening]
    extent: Rect

    @property
    def rects(self) -> list[Rect]:
        return self.free + self.carves


def tile_family(type_name: str) -> str:
    return "urban" if type_name.startswith("Urban") else "tunnel"


def place_tile(inc: Include, tt: TileType, blocked: Sequence[bool], res: float) -> PlacedTile:
    """Free rectangles and carves of one tile (see the package docstring of
    ``toolkit.worldgen.subt``). Carves reach one cell (``res``) past the neighbour's half
    of the wall."""
    family = tile_family(tt.name)
    cap = BAND_HALF_WIDTH_CAP_M[family]
    s = WALL_M / 2
    conns = tt.connections
    x0, x1, y0, y1 = tt.footprint
    if len(conns):
        x0, x1 = min(x0, conns[:, 0].min()), max(x1, conns[:, 0].max())
        y0, y1 = min(y0, conns[:, 1].min()), max(y1, conns[:, 1].max())
    ext = (x0, x1, y0, y1)
    inner = (x0 + s, x1 - s, y0 + s, y1 - s)
    c, sn = math.cos(inc.yaw), math.sin(inc.yaw)

    boxes: list[tuple[float, float, float, float]] = []
    carves: list[tuple[float, float, float, float]] = []
    band_half: dict[int, float] = {}
    fx0, fx1, fy0, fy1 = tt.footprint
    for k, (cx, cy, _cz) in enumerate(conns):
        axial_y = abs(cx) <= AXIAL_TOL_M and abs(cy) > AXIAL_TOL_M  # opening on the y axis
        axial_x = abs(cy) <= AXIAL_TOL_M and abs(cx) > AXIAL_TOL_M
        if not (axial_x or axial_y):
            continue
        across = (-fx0, fx1) if axial_y else (-fy0, fy1)  # footprint either side of the axis
        hw = min(cap, *(d for d in across if d > 0)) if any(d > 0 for d in across) else cap
        h = hw - s
        band_half[k] = h
        if tt.kind == "corridor":
            if axial_y:
                lo, hi = (cy, h) if cy < 0 else (-h, cy)
                boxes.append(clip((-h, h, lo, hi), inner))
            else:
                lo, hi = (cx, h) if cx < 0 else (-h, cx)
                boxes.append(clip((lo, hi, -h, h), inner))
    if tt.kind == "room":
        boxes.append(inner)

    openings = []
    for k, (cx, cy, cz) in enumerate(conns):
        wx, wy = inc.x + c * cx - sn * cy, inc.y + sn * cx + c * cy
        openings.append(Opening(wx, wy, inc.z + cz, blocked=bool(blocked[k])))
        if blocked[k]:
            continue
        # outward normal: the side of the extent nearest the opening (axis direction for
        # axial openings)
        if k in band_half:
            axial_y = abs(cx) <= AXIAL_TOL_M
            side = (3 if cy > 0 else 2) if axial_y else (1 if cx > 0 else 0)
            half = band_half[k] if tt.kind == "corridor" else cap - s
        else:
            dists = (cx - ext[0], ext[1] - cx, cy - ext[2], ext[3] - cy)
            side = int(np.argmin(dists))
            half = DOOR_HALF_WIDTH_M
        depth = s + res
        inward = depth
        if k not in band_half and tt.kind == "corridor":
            inward = max(depth, abs(cx) if side < 2 else abs(cy))  # reach the corridor axis
        if side == 0:
            carves.append((cx - depth, cx + inward, cy - half, cy + half))
        elif side == 1:
            carves.append((cx - inward, cx + depth, cy - half, cy + half))
        elif side == 2:
            carves.append((cx - half, cx + half, cy - depth, cy + inward))
        else:
            carves.append((cx - half, cx + half, cy - inward, cy + depth))

    free = [r for r in (box_rect(b, inc.x, inc.y, c, sn) for b in boxes) if r is not None]
    carve_rects = [r for r in (box_rect(b, inc.x, inc.y, c, sn) for b in carves) if r is not None]
    extent = box_rect(ext, inc.x, inc.y, c, sn)
    assert extent is not None  # catalog boxes have positive size
    return PlacedTile(inc.name, inc.type, family, tt.kind, (inc.x, inc.y, inc.z, inc.yaw), free, carve_rects, openings, extent)
