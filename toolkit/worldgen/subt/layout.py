"""A world file read against the catalog: classifying includes, placing the tiles,
closing the openings blockers sit at, matching openings and drawing seams."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import DEFAULT_RESOLUTION
from toolkit.worldgen.subt.catalog import TileType, base_type
from toolkit.worldgen.subt.constants import (
    ARTIFACT_TYPES,
    BLOCKER_DZ_M,
    BLOCKER_TYPE,
    BLOCKER_XY_TOL_M,
    JERSEY_BARRIER_TYPE,
    MATCH_TOL_M,
    NON_STRUCTURAL_TYPES,
    SAME_POINT_M,
    SEAM_SLOP_M,
    STAGING_NAME,
    WALL_M,
)
from toolkit.worldgen.subt.sdf import Include
from toolkit.worldgen.subt.shapes import Rect, aabb
from toolkit.worldgen.subt.tile import PlacedTile, place_tile


@dataclasses.dataclass
class Layout:
    """A world file read against a catalog: what the grid is drawn from.

    Attributes:
        includes: every include of the file.
        tiles: structural includes (tiles and the staging area), placed.
        staging: the staging area's placed tile, or None.
        blockers, barriers, artifacts: the non-structural includes of those kinds.
        guessed_types: catalog types with guessed footprints that the world uses.
        extended_types: types whose footprint was grown to contain an opening.
        tilted: tiles with a roll or pitch (ignored).
        seams: walls drawn where the extents of two tiles overlap by a thin strip
            (see ``SEAM_SLOP_M``).
    """

    includes: list[Include]
    tiles: list[PlacedTile]
    staging: PlacedTile | None
    blockers: list[Include]
    barriers: list[Include]
    artifacts: list[Include]
    guessed_types: list[str]
    extended_types: list[str]
    tilted: list[str]
    seams: list[Rect]

    @property
    def by_name(self) -> dict[str, PlacedTile]:
        return {t.name: t for t in self.tiles}


def build_layout(
    includes: Sequence[Include], catalog: dict[str, TileType], resolution: float = DEFAULT_RESOLUTION, source: str = "<sdf>"
) -> Layout:
    """Classify the includes, check every tile type is in the catalog, close the openings
    that blockers sit at, and place every structural tile for a grid of ``resolution``."""
    structural: list[tuple[Include, TileType]] = []
    missing: set[str] = set()
    blockers, barriers, artifacts = [], [], []
    for inc in includes:
        if inc.type == BLOCKER_TYPE:
            blockers.append(inc)
        elif inc.type == JERSEY_BARRIER_TYPE:
            barriers.append(inc)
        elif inc.type in ARTIFACT_TYPES:
            artifacts.append(inc)
        elif inc.type in NON_STRUCTURAL_TYPES:
            continue
        else:
            tt = catalog.get(inc.type) or catalog.get(base_type(inc.type))
            if tt is None:
                missing.add(inc.type)
            else:
                structural.append((inc, tt))
    if missing:
        names = ", ".join(repr(m) for m in sorted(missing))
        raise AutosearchError(
            f"SubT world {source!r} uses tile types missing from the catalog: {names}; "
            "add them to tile_catalog.json (kind, footprint_m, connections_xyz_m) or pass another --catalog"
        )
    if not structural:
        raise AutosearchError(f"SubT world {source!r} has no tiles (only non-structural includes): pass a SubT world .sdf")

    # openings in world coordinates, then which blockers close them
    bxyz = np.array([[b.x, b.y, b.z] for b in blockers], dtype=np.float64).reshape(-1, 3)
    # each blocker's nearest opening point (over all tiles): it closes the openings there
    nearest = np.full(len(bxyz), np.inf)
    for inc, tt in structural:
        if len(bxyz) and len(tt.connections):
            c, s = math.cos(inc.yaw), math.sin(inc.yaw)
            wx = inc.x + c * tt.connections[:, 0] - s * tt.connections[:, 1]
            wy = inc.y + s * tt.connections[:, 0] + c * tt.connections[:, 1]
            d = np.hypot(bxyz[None, :, 0] - wx[:, None], bxyz[None, :, 1] - wy[:, None])
            nearest = np.minimum(nearest, d.min(axis=0))
    tiles: list[PlacedTile] = []
    for inc, tt in structural:
        c, s = math.cos(inc.yaw), math.sin(inc.yaw)
        conns = tt.connections
        blocked = np.zeros(len(conns), dtype=bool)
        if len(bxyz) and len(conns):
            wx = inc.x + c * conns[:, 0] - s * conns[:, 1]
            wy = inc.y + s * conns[:, 0] + c * conns[:, 1]
            wz = inc.z + conns[:, 2]
            dxy = np.hypot(bxyz[None, :, 0] - wx[:, None], bxyz[None, :, 1] - wy[:, None])
            dz = bxyz[None, :, 2] - wz[:, None]
            at_point = (dxy <= BLOCKER_XY_TOL_M) & (dxy <= nearest[None, :] + SAME_POINT_M)
            blocked = (at_point & (dz >= BLOCKER_DZ_M[0]) & (dz <= BLOCKER_DZ_M[1])).any(axis=1)
        tiles.append(place_tile(inc, tt, blocked, resolution))

    # which openings face another tile's opening (diagnostic: the rest are open ends)
    ops = [(i, o) for i, t in enumerate(tiles) for o in t.openings]
    if ops:
        xy = np.array([[o.x, o.y] for _, o in ops])
        owner = np.array([i for i, _ in ops])
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        near = (d <= MATCH_TOL_M) & (owner[:, None] != owner[None, :])
        for (_, o), m in zip(ops, near.any(axis=1)):
            o.matched = bool(m)

    used = {tt.name: tt for _, tt in structural}
    guessed = sorted(n for n, tt in used.items() if tt.guessed)
    extended = sorted(
        n
        for n, tt in used.items()
        if len(tt.connections)
        and (
            tt.connections[:, 0].min() < tt.footprint[0] - 1e-9
            or tt.connections[:, 0].max() > tt.footprint[1] + 1e-9
            or tt.connections[:, 1].min() < tt.footprint[2] - 1e-9
            or tt.connections[:, 1].max() > tt.footprint[3] + 1e-9
        )
    )
    tilted = sorted({inc.name for inc, _ in structural if abs(inc.roll) > 1e-3 or abs(inc.pitch) > 1e-3})
    staging = next((t for t in tiles if t.name == STAGING_NAME), None)
    return Layout(list(includes), tiles, staging, blockers, barriers, artifacts, guessed, extended, tilted, _seams(tiles))


def _seams(tiles: Sequence[PlacedTile]) -> list[Rect]:
    """Walls between tiles whose extents overlap by a thin strip (at most ``SEAM_SLOP_M``
    deep): the footprints are measured on a 1 m lattice, and some tiles that reach into a
    neighbouring cell (service rooms) overlap the next tile by about a metre, which would
    join two tiles the wall keeps apart. The seam is the strip grown by half a wall on each
    side; openings are carved after the seams, so openings through them stay open. Deep
    overlaps (stacked storeys, the wide platforms) are left as they are. Only tiles whose
    yaw is a multiple of 90 degrees get seams."""
    boxes = [(i, b) for i, t in enumerate(tiles) if (b := aabb(t.extent)) is not None]
    if len(boxes) < 2:
        return []
    arr = np.array([b for _, b in boxes])
    s = WALL_M / 2
    w = np.minimum(arr[:, None, 1], arr[None, :, 1]) - np.maximum(arr[:, None, 0], arr[None, :, 0])
    h = np.minimum(arr[:, None, 3], arr[None, :, 3]) - np.maximum(arr[:, None, 2], arr[None, :, 2])
    thin = (w > 1e-6) & (h > 1e-6) & (np.minimum(w, h) <= SEAM_SLOP_M) & (np.maximum(w, h) > SEAM_SLOP_M)
    seams = []
    for a, b in zip(*np.nonzero(np.triu(thin, 1))):
        x0, x1 = max(arr[a, 0], arr[b, 0]), min(arr[a, 1], arr[b, 1])
        y0, y1 = max(arr[a, 2], arr[b, 2]), min(arr[a, 3], arr[b, 3])
        if x1 - x0 <= y1 - y0:
            x0, x1 = x0 - s, x1 + s
        else:
            y0, y1 = y0 - s, y1 + s
        seams.append(Rect((x0 + x1) / 2, (y0 + y1) / 2, 1.0, 0.0, (x1 - x0) / 2, (y1 - y0) / 2))
    return seams
