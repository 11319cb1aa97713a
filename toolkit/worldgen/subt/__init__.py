"""Importer for DARPA SubT tile worlds (osrf/subt ``subt_ign/worlds``, Apache-2.0).

A SubT world file (``.sdf``) is a flat list of ``<include>`` elements: tiles (``tile_N``),
the staging area, blockers that close openings, and artifacts. The wall meshes of the
tiles are not public, so this importer draws each tile schematically from the facts in
``tile_catalog.json`` (openings, footprint, kind) and projects every floor onto one 2-D
occupancy grid. Results on these worlds are "SubT layouts, schematic interiors".

Geometry (tile frame first, then rotated by the pose yaw and translated; any yaw works
because every shape is a rectangle tested exactly against cell centres):

- A tile's *extent* is its catalog footprint (an axis-aligned box) grown, where needed,
  to contain all its openings (some measured footprints stop short of an opening).
- Walls: every tile's free space stays ``WALL_M / 2`` inside its extent, so two tiles whose
  extents touch are separated by ``WALL_M`` of wall unless an opening joins them.
- ``room`` tiles: the whole extent (less the wall) is free: an open box.
- ``corridor`` tiles: one band per *axial* opening (an opening on the tile's x or y axis),
  running from the tile origin (less a back cap of half the band width, which fills the
  junction) to the opening. The band's half-width is the footprint's extent across the band
  direction, measured from the band's axis on its narrower side, capped at
  ``BAND_HALF_WIDTH_CAP_M`` (4 m urban, 3 m tunnel), less half a wall: e.g. ``Urban
  Straight`` (footprint x in [-4, 4]) gives a 7 m corridor, the tunnel tiles 5 m.
- Openings: each opening not closed by a blocker is carved through the wall as a
  rectangle centred on it, ``WALL_M / 2 + one cell`` deep on both sides of the extent's
  side, so that it meets the matching opening (or free space) of the adjacent tile.
  Axial openings are as wide as the band (corridors) or ``BAND_HALF_WIDTH_CAP_M - WALL_M / 2``
  (rooms); off-axis openings are doors ``2 * DOOR_HALF_WIDTH_M`` wide (the side doors of
  ``Urban Straight Door ...`` tiles into service rooms, the staging area's door). A corridor
  door is carved inward as far as the corridor axis so that it reaches the band.
- Seams: where the extents of two tiles overlap by a thin strip (at most ``SEAM_SLOP_M``;
  e.g. a 33 m service room reaching 1 m into the next row's corridor) a wall is drawn along
  the strip before the openings are carved; deep overlaps (stacked storeys) are left.
- Blockers (``Tunnel Tile Blocker``): a blocker closes the openings (of every tile) at the
  opening point nearest to it, if that point is within ``BLOCKER_XY_TOL_M`` horizontally,
  and only those whose z is 1 m above to 3.5 m below the blocker (``BLOCKER_DZ_M``):
  blockers stand on the floor of the storey they close, so a blocker on one storey leaves
  the opening of another storey at the same point open (without this, urban_circuit_02
  falls apart into three regions and four of its graph edges break).
- Floors: all z levels are projected onto one map (stacked tiles overlap in 2-D; stairs,
  ramps and shafts become flat floor).
- ``Jersey Barrier`` includes (tunnel staging areas) are drawn as occupied boxes of
  ``JERSEY_BARRIER_SIZE_M``; artifacts, the base station and fiducials are not drawn.
- Artifacts (``Rescue Randy Sitting``, ``Vent``, ...) become the world's ``artifacts``:
  type and (x, y), storeys projected; one off the drawn free space moves to the nearest
  free cell the camera could see, within ``ARTIFACT_SNAP_M`` (``subt.artifacts``).

The start is the SubT robot spawn point in the staging area: the staging pose for the
tunnel staging area, the launch file's spawn offset (6, 27) m for the urban starting area
(osrf/subt ``subt_ign/launch/urban_circuit.ign``), moved to the nearest allowed cell of the
staging area (then of the whole map) with ``nearest_start`` if needed.

After the grid is drawn, the ``.dot`` tile graph beside the ``.sdf`` (when present) is
checked with ``check_dot``, and then the world is cut down to the free space reachable from
the start (``keep_reachable``); provenance records both.

Modules (each imports only from those above it):

- ``constants``: include type names and the geometry rules' numbers.
- ``files``: reading input files, with errors that say how to fix them.
- ``catalog``: ``TileType`` and ``load_catalog`` (``tile_catalog.json``).
- ``sdf``: ``Include`` and ``parse_sdf`` (the world file's includes).
- ``shapes``: ``Rect``, the one shape drawn, and box helpers.
- ``tile``: placing one tile (free rectangles, opening carves, openings).
- ``layout``: ``build_layout``: classifying includes, blockers, opening matches, seams.
- ``raster``: painting rectangles onto cells; ``rasterise``.
- ``joins``: per-tile cell masks and the robot-reachable joined test.
- ``dot``: ``parse_dot``, ``check_dot`` and ``DotCheck`` (the ``.dot`` tile graph check).
- ``artifacts``: ``place_artifacts``, the artifact includes on the imported map.
- ``importer``: ``import_subt``, the start pose and provenance.
"""

from toolkit.worldgen.subt.catalog import TileType, base_type, load_catalog
from toolkit.worldgen.subt.constants import (
    ARTIFACT_TYPES,
    AXIAL_TOL_M,
    BAND_HALF_WIDTH_CAP_M,
    BLOCKER_DZ_M,
    BLOCKER_TYPE,
    BLOCKER_XY_TOL_M,
    DIFFICULTY_AREA_M2,
    DOOR_HALF_WIDTH_M,
    JERSEY_BARRIER_SIZE_M,
    JERSEY_BARRIER_TYPE,
    LIGHTS_SUFFIX,
    MARGIN_M,
    MATCH_TOL_M,
    NON_STRUCTURAL_TYPES,
    SEAM_SLOP_M,
    STAGING_NAME,
    STAGING_SPAWN_M,
    WALL_M,
)
from toolkit.worldgen.subt.dot import DOT_CRITERION, DotCheck, check_dot, parse_dot
from toolkit.worldgen.subt.importer import import_subt
from toolkit.worldgen.subt.layout import Layout, build_layout
from toolkit.worldgen.subt.raster import rasterise
from toolkit.worldgen.subt.sdf import Include, parse_sdf
from toolkit.worldgen.subt.shapes import Rect
from toolkit.worldgen.subt.tile import Opening, PlacedTile

__all__ = [
    "ARTIFACT_TYPES",
    "AXIAL_TOL_M",
    "BAND_HALF_WIDTH_CAP_M",
    "BLOCKER_DZ_M",
    "BLOCKER_TYPE",
    "BLOCKER_XY_TOL_M",
    "DIFFICULTY_AREA_M2",
    "DOOR_HALF_WIDTH_M",
    "DOT_CRITERION",
    "JERSEY_BARRIER_SIZE_M",
    "JERSEY_BARRIER_TYPE",
    "LIGHTS_SUFFIX",
    "MARGIN_M",
    "MATCH_TOL_M",
    "NON_STRUCTURAL_TYPES",
    "SEAM_SLOP_M",
    "STAGING_NAME",
    "STAGING_SPAWN_M",
    "WALL_M",
    "DotCheck",
    "Include",
    "Layout",
    "Opening",
    "PlacedTile",
    "Rect",
    "TileType",
    "base_type",
    "build_layout",
    "check_dot",
    "import_subt",
    "load_catalog",
    "parse_dot",
    "parse_sdf",
    "rasterise",
]
