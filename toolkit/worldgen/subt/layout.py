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
    structural, blockers, barriers, artifacts = _classify(includes, catalog, source)
    blocked = _blocked_openings(structural, blockers)
    tiles = [place_tile(inc, tt, closed, resolution) for (inc, tt), closed in zip(structural, blocked)]
    _match_openings(tiles)
    used = {tt.name: tt for _, tt in structural}
    guessed = sorted(n for n, tt in used.items() if tt.guessed)
    extended = sorted(n for n, tt in used.items() if _openings_outside_footprint(tt))
    tilted = sorted({inc.name for inc, _ in structural if abs(inc.roll) > 1e-3 or abs(inc.pitch) > 1e-3})
    staging = next((t for t in tiles if t.name == STAGING_NAME), None)
    return Layout(list(includes), tiles, staging, blockers, barriers, artifacts, guessed, extended, tilted, _seams(tiles))


def _classify(
    includes: Sequence[Include], catalog: dict[str, TileType], source: str
) -> tuple[list[tuple[Include, TileType]], list[Include], list[Include], list[Include]]:
    """``(structural, blockers, barriers, artifacts)``: the includes sorted by what the
    importer does with them, in file order; a structural include comes with its catalog
    type (found with or without `` Lights``), and the rest (base station, fiducials) are
    dropped. Raises ``AutosearchError`` naming every type missing from the catalog, or
    when the file has no structural include at all."""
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
    return structural, blockers, barriers, artifacts


def _world_openings(inc: Include, tt: TileType) -> np.ndarray:
    """float64 (K, 3) the openings (x, y, z) of ``tt`` at the pose of ``inc`` (yaw only:
    roll and pitch are ignored, as everywhere in the importer)."""
    c, s = math.cos(inc.yaw), math.sin(inc.yaw)
    conns = tt.connections
    wx = inc.x + c * conns[:, 0] - s * conns[:, 1]
    wy = inc.y + s * conns[:, 0] + c * conns[:, 1]
    return np.column_stack([wx, wy, inc.z + conns[:, 2]])


def _xy_distances(openings: np.ndarray, bxyz: np.ndarray) -> np.ndarray:
    """float64 (K, B) horizontal distance from each opening (float64 (K, 3)) to each
    blocker (float64 (B, 3))."""
    return np.hypot(bxyz[None, :, 0] - openings[:, 0, None], bxyz[None, :, 1] - openings[:, 1, None])


def _blocked_openings(structural: Sequence[tuple[Include, TileType]], blockers: Sequence[Include]) -> list[np.ndarray]:
    """Per structural tile, bool (K,): which of its openings a blocker closes.

    A blocker closes the openings (of every tile) at the opening point nearest to it,
    when that point is within ``BLOCKER_XY_TOL_M`` horizontally, and only those whose z
    lies within ``BLOCKER_DZ_M`` of the blocker's: a blocker closes its own storey.
    """
    bxyz = np.array([[b.x, b.y, b.z] for b in blockers], dtype=np.float64).reshape(-1, 3)
    placed = [_world_openings(inc, tt) if len(bxyz) and len(tt.connections) else None for inc, tt in structural]
    nearest = np.full(len(bxyz), np.inf)  # (B,): each blocker's nearest opening point, over all tiles
    for ops in placed:
        if ops is not None:
            nearest = np.minimum(nearest, _xy_distances(ops, bxyz).min(axis=0))
    blocked = []
    for (_, tt), ops in zip(structural, placed):
        if ops is None:
            blocked.append(np.zeros(len(tt.connections), dtype=bool))
            continue
        dxy = _xy_distances(ops, bxyz)
        dz = bxyz[None, :, 2] - ops[:, 2, None]
        at_point = (dxy <= BLOCKER_XY_TOL_M) & (dxy <= nearest[None, :] + SAME_POINT_M)
        blocked.append((at_point & (dz >= BLOCKER_DZ_M[0]) & (dz <= BLOCKER_DZ_M[1])).any(axis=1))
    return blocked


def _match_openings(tiles: Sequence[PlacedTile]) -> None:
    """Mark each opening ``matched`` that faces another tile's opening within
    ``MATCH_TOL_M`` (a diagnostic: the rest are open ends)."""
    ops = [(i, o) for i, t in enumerate(tiles) for o in t.openings]
    if not ops:
        return
    xy = np.array([[o.x, o.y] for _, o in ops])
    owner = np.array([i for i, _ in ops])
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    near = (d <= MATCH_TOL_M) & (owner[:, None] != owner[None, :])
    for (_, o), m in zip(ops, near.any(axis=1)):
        o.matched = bool(m)


def _openings_outside_footprint(tt: TileType) -> bool:
    """Whether an opening of ``tt`` lies outside its catalog footprint (beyond 1e-9 m of
    rounding), so that ``place_tile`` grows the tile's extent to contain it."""
    conns = tt.connections
    if not len(conns):
        return False
    x0, x1, y0, y1 = tt.footprint
    return bool(
        conns[:, 0].min() < x0 - 1e-9
        or conns[:, 0].max() > x1 + 1e-9
        or conns[:, 1].min() < y0 - 1e-9
        or conns[:, 1].max() > y1 + 1e-9
    )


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
