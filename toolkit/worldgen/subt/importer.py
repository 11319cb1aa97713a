"""``import_subt``: a SubT world file to a ``World``, with its start pose and provenance."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import DEFAULT_RESOLUTION, OCCUPIED, ROBOT_RADIUS, START_MARGIN
from toolkit.worldgen.subt.artifacts import place_artifacts
from toolkit.worldgen.subt.catalog import CATALOG_FIX, default_catalog, parse_catalog
from toolkit.worldgen.subt.constants import (
    BAND_HALF_WIDTH_CAP_M,
    DIFFICULTY_AREA_M2,
    DOOR_HALF_WIDTH_M,
    JERSEY_BARRIER_SIZE_M,
    SEAM_SLOP_M,
    STAGING_SPAWN_M,
    WALL_M,
)
from toolkit.worldgen.subt.dot import check_layout, parse_dot
from toolkit.worldgen.subt.files import read_bytes
from toolkit.worldgen.subt.layout import Layout, build_layout
from toolkit.worldgen.subt.raster import paint, rasterise
from toolkit.worldgen.subt.sdf import parse_sdf
from toolkit.worldgen.subt.tile import tile_family
from toolkit.worldgen.world import World, check_resolution, disc_fits, keep_reachable, nearest_start, point_on


def _start(layout: Layout, grid: np.ndarray, res: float, origin: tuple[float, float]) -> tuple[tuple[float, float, float], str]:
    st = layout.staging
    if st is None:
        t = layout.tiles[0]
        return nearest_start(grid, res, origin, t.pose[0], t.pose[1], t.pose[3]), f"no staging area: {t.name}'s pose"
    x, y, _z, yaw = st.pose
    dx, dy = STAGING_SPAWN_M.get(st.type, (0.0, 0.0))
    sx, sy = x + math.cos(yaw) * dx - math.sin(yaw) * dy, y + math.sin(yaw) * dx + math.cos(yaw) * dy
    what = f"staging area spawn point ({sx:g}, {sy:g})"
    if point_on(disc_fits(grid, ROBOT_RADIUS + START_MARGIN, res), res, origin, sx, sy):
        return (sx, sy, yaw), what
    own = np.zeros(grid.shape, dtype=bool)
    for rect in st.rects:
        paint(own, rect, origin, res)
    try:
        pose = nearest_start(np.where(own, grid, OCCUPIED), res, origin, sx, sy, yaw)
        return pose, what + ", moved to the nearest allowed cell of the staging area"
    except AutosearchError:
        return nearest_start(grid, res, origin, sx, sy, yaw), what + ", moved to the nearest allowed cell"


def import_subt(
    sdf_path: str | os.PathLike,
    catalog_path: str | os.PathLike | None = None,
    resolution: float = DEFAULT_RESOLUTION,
    name: str | None = None,
) -> World:
    """Import a SubT tile world (``.sdf``) as a ``World`` (see the package docstring,
    ``toolkit.worldgen.subt``).

    Args:
        sdf_path: the world file, e.g. ``.../subt/worlds/urban_circuit_01.sdf``.
        catalog_path: ``tile_catalog.json``; default: the one in the sdf's parent's parent
            folder.
        resolution: metres per cell.
        name: world name; default: the sdf's stem.

    Returns a world of kind ``subt-urban`` or ``subt-tunnel`` whose free space is the
    region reachable from the staging area. Raises ``AutosearchError`` for a missing,
    unreadable or malformed file, tile types missing from the catalog, or a bad resolution.
    """
    sdf_path = Path(sdf_path)
    res = check_resolution(resolution, "--resolution")
    raw = read_bytes(sdf_path, "SubT world", "pass the path of a SubT world .sdf (e.g. subt/worlds/urban_circuit_01.sdf)")
    catalog_path = Path(catalog_path) if catalog_path is not None else default_catalog(sdf_path)
    catalog_raw = read_bytes(catalog_path, "SubT tile catalog", CATALOG_FIX)
    catalog = parse_catalog(catalog_raw, catalog_path)
    includes = parse_sdf(raw, str(sdf_path))
    layout = build_layout(includes, catalog, res, str(sdf_path))
    grid, origin = rasterise(layout, res, str(sdf_path))
    dot = _check_dot_graph(sdf_path, grid, res, origin, layout)
    try:
        start, start_source = _start(layout, grid, res, origin)
    except AutosearchError:
        raise AutosearchError(
            f"SubT world {str(sdf_path)!r}: no cell at {res:g} m leaves room for the robot to start; "
            "check the catalog footprints or use a finer --resolution"
        ) from None
    name = name if name is not None else sdf_path.stem
    drawn = World(grid=grid, resolution=res, origin=origin, start=start, name=name, kind=_world_kind(layout))
    kept = keep_reachable(drawn)
    reachable = kept.free_area_m2
    artifacts, placement = place_artifacts(layout.artifacts, kept)
    provenance = _provenance(
        sdf_path, raw, catalog_raw, layout,
        dot=dot, start_source=start_source, placement=placement,
        free_drawn=drawn.free_area_m2, free_kept=reachable,
    )
    difficulty = float(min(1.0, reachable / DIFFICULTY_AREA_M2))
    return dataclasses.replace(kept, difficulty=round(difficulty, 4), provenance=provenance, artifacts=artifacts)


def _check_dot_graph(
    sdf_path: Path, grid: np.ndarray, res: float, origin: tuple[float, float], layout: Layout
) -> dict[str, Any] | None:
    """The check of the ``.dot`` tile graph beside ``sdf_path`` against the uint8 (H, W)
    ``grid`` (``DotCheck.as_dict``), or None when the world has no ``.dot`` file."""
    dot_path = sdf_path.with_suffix(".dot")
    if not dot_path.is_file():
        return None
    vertices, edges = parse_dot(dot_path)
    return check_layout(grid, res, origin, layout, vertices, edges).as_dict()


def _world_kind(layout: Layout) -> str:
    """``subt-urban`` or ``subt-tunnel``: the staging area's family when it is a known
    one, else the family most tiles belong to (ties urban)."""
    st_type = layout.staging.type if layout.staging is not None else ""
    if st_type in STAGING_SPAWN_M:
        return "subt-urban" if tile_family(st_type) == "urban" else "subt-tunnel"
    families = [t.family for t in layout.tiles if t is not layout.staging]
    return "subt-urban" if families.count("urban") >= families.count("tunnel") else "subt-tunnel"


def _opening_counts(layout: Layout) -> dict[str, int]:
    """How many openings the tiles have, how many blockers close, and how many lead
    nowhere (neither closed nor facing another tile's opening)."""
    openings = [o for t in layout.tiles for o in t.openings]
    return {
        "total": len(openings),
        "blocked": sum(o.blocked for o in openings),
        "open_ends": sum(not o.blocked and not o.matched for o in openings),
    }


#: What every SubT import draws schematically, whatever the world.
_SCHEMATIC = (
    "wall meshes unavailable: tiles drawn from catalog footprints and openings",
    "interiors schematic: rooms are open boxes, corridors are bands from the tile origin to each axial opening",
    "floors projected: all z levels drawn on one 2-D map (stairs, ramps and shafts are flat floor)",
    f"walls {WALL_M:g} m thick between touching tiles; corridor bands at most "
    f"{2 * BAND_HALF_WIDTH_CAP_M['urban'] - WALL_M:g} m (urban) / "
    f"{2 * BAND_HALF_WIDTH_CAP_M['tunnel'] - WALL_M:g} m (tunnel) wide; side doors {2 * DOOR_HALF_WIDTH_M:g} m wide",
)


def _approximations(
    layout: Layout, counts: dict[str, int], dot: dict[str, Any] | None, dot_name: str, placement: dict[str, Any]
) -> list[str]:
    """The provenance's ``approximate``: one sentence per way this world's map departs
    from the real course, so a reader of a result knows what it was measured on
    (``counts``: ``_opening_counts``)."""
    approximate = [
        *_SCHEMATIC,
        f"blocked openings: {counts['blocked']} of {counts['total']} closed by Tunnel Tile Blockers "
        "(no opening carved)",
    ]
    if layout.guessed_types:
        approximate.append("guessed footprints used for: " + ", ".join(layout.guessed_types))
    if layout.extended_types:
        approximate.append("footprints grown to contain their openings for: " + ", ".join(layout.extended_types))
    if layout.barriers:
        length, width = JERSEY_BARRIER_SIZE_M
        approximate.append(f"{len(layout.barriers)} Jersey barriers drawn as occupied {length:g} x {width:g} m boxes")
    if dot is None:
        approximate.append(f"no .dot tile graph beside the .sdf ({dot_name}): the check that every graph edge "
                           "is joined in the free space was skipped")
    if layout.tilted:
        approximate.append("roll and pitch ignored for: " + ", ".join(layout.tilted))
    if placement["moved"] or placement["dropped"]:
        far = max(a["distance_m"] for a in placement["moved"] + placement["dropped"])
        approximate.append(
            f"{len(placement['moved'])} of {len(layout.artifacts)} artifacts moved onto the nearest free cell the "
            f"camera could see and {len(placement['dropped'])} dropped (schematic interiors; farthest {far:g} m): "
            "see artifact_placement"
        )
    if layout.seams:
        approximate.append(f"{len(layout.seams)} walls drawn where two tiles' footprints overlap by at most {SEAM_SLOP_M:g} m")
    if dot is not None and dot["unlisted_joins"]:
        approximate.append(
            f"{len(dot['unlisted_joins'])} tile pairs joined in 2-D that the .dot graph does not join "
            "(storeys stacked or overhanging at one place, projected): see dot_check.unlisted_joins"
        )
    return approximate


def _provenance(
    sdf_path: Path,
    raw: bytes,
    catalog_raw: bytes,
    layout: Layout,
    *,
    dot: dict[str, Any] | None,
    start_source: str,
    placement: dict[str, Any],
    free_drawn: float,
    free_kept: float,
) -> dict[str, Any]:
    """The imported world's provenance: where the file came from (and the hashes of it
    and the catalog), what was approximated, what the layout holds, and how much free
    area the cut to the reachable region (``free_drawn`` to ``free_kept`` m²) dropped."""
    counts = _opening_counts(layout)
    return {
        "source": f"osrf/subt subt_ign/worlds/{sdf_path.name}",
        "licence": "Apache-2.0",
        "sha256": hashlib.sha256(raw).hexdigest(),
        "catalog_sha256": hashlib.sha256(catalog_raw).hexdigest(),
        "importer": "subt",
        "label": "SubT layouts, schematic interiors",
        "approximate": _approximations(layout, counts, dot, sdf_path.with_suffix(".dot").name, placement),
        "tiles": sum(1 for t in layout.tiles if t is not layout.staging),
        "staging": layout.staging.type if layout.staging is not None else "",
        "start": start_source,
        "openings": counts,
        "artifacts": [{"type": a.type, "x": a.x, "y": a.y, "z": a.z} for a in layout.artifacts],
        "artifact_placement": placement,
        "dot_check": dot,
        "free_m2_drawn": free_drawn,
        "free_m2_dropped": free_drawn - free_kept,
        "difficulty": f"reachable free area / {DIFFICULTY_AREA_M2:g} m2, clipped to [0, 1]",
    }
