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

The start is the SubT robot spawn point in the staging area: the staging pose for the
tunnel staging area, the launch file's spawn offset (6, 27) m for the urban starting area
(osrf/subt ``subt_ign/launch/urban_circuit.ign``), moved to the nearest allowed cell of the
staging area (then of the whole map) with ``nearest_start`` if needed.

After the grid is drawn, the ``.dot`` tile graph beside the ``.sdf`` (when present) is
checked with ``check_dot``, and then the world is cut down to the free space reachable from
the start (``keep_reachable``); provenance records both.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import urllib.parse
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import (
    DEFAULT_RESOLUTION,
    FREE,
    GRID_DTYPE,
    MAX_GRID_CELLS_PER_SIDE,
    OCCUPIED,
    ROBOT_RADIUS,
    START_MARGIN,
)
from toolkit.worldgen.world import World, disc_fits, keep_reachable, nearest_start

# --- include types ------------------------------------------------------------------
#: Suffix of tile variants that share the geometry of the plain tile.
LIGHTS_SUFFIX = " Lights"
#: Closes the opening it sits at.
BLOCKER_TYPE = "Tunnel Tile Blocker"
#: Include name of the staging area (the start).
STAGING_NAME = "staging_area"
#: Small obstacle around the tunnel staging area (the model name ends in a space, which is
#: stripped here like every type name).
JERSEY_BARRIER_TYPE = "Jersey Barrier"
#: Objects that SubT teams searched for: not structure, their poses go to provenance.
ARTIFACT_TYPES = frozenset(
    {
        "Rescue Randy Sitting",
        "JanSport Backpack Red",
        "Samsung J8 Black",
        "Black and Decker Cordless Drill",
        "Fire Extinguisher",
        "Vent",
        "Gas",
    }
)
#: Includes that are not drawn as walls.
NON_STRUCTURAL_TYPES = frozenset({BLOCKER_TYPE, "Base Station", "Fiducial", JERSEY_BARRIER_TYPE}) | ARTIFACT_TYPES

# --- geometry (metres) ----------------------------------------------------------------
#: Wall thickness between two tiles whose extents touch (each tile keeps half of it).
WALL_M = 1.0
#: Largest half-width of a corridor band (and of a room's axial opening), per family,
#: before half a wall is taken off: urban corridors 7 m wide, tunnels 5 m.
BAND_HALF_WIDTH_CAP_M = {"urban": 4.0, "tunnel": 3.0}
#: Half-width of an off-axis opening (a door into a service room or the staging area).
DOOR_HALF_WIDTH_M = 1.0
#: An opening is axial when its tile-frame x or y is within this of 0.
AXIAL_TOL_M = 0.5
#: A blocker closes the openings at the opening point nearest to it (horizontally, all
#: tiles), if that point is within this distance (the shipped worlds put blockers 0-1 m
#: (tunnel) and 0-4 m (urban) from the opening they close) ...
BLOCKER_XY_TOL_M = 4.5
#: ... and only those with blocker z - opening z in this range (blockers stand on the
#: floor of the level they close: 0-3 m above the opening's z), so that a blocker on one
#: storey leaves an opening of another storey at the same point open.
BLOCKER_DZ_M = (-1.0, 3.5)
# Openings within this of a blocker's nearest opening point are at that point.
_SAME_POINT_M = 0.5
#: Two tiles whose extents overlap by a strip at most this deep get a wall along it.
SEAM_SLOP_M = 1.5
#: Two openings of different tiles closer than this (horizontally) face each other.
MATCH_TOL_M = 1.0
#: Jersey barrier box (length along its x, width), metres.
JERSEY_BARRIER_SIZE_M = (4.0, 0.6)
#: Occupied margin around the union of the tiles.
MARGIN_M = 3.0
#: Robot spawn point in the staging area's frame, per staging type (osrf/subt launch files:
#: urban_circuit.ign spawnWorldXPos/YPos = 6, 27; the tunnel circuit spawns at 0, 0).
STAGING_SPAWN_M = {"Urban Starting Area": (6.0, 27.0), "subt_tunnel_staging_area": (0.0, 0.0)}
#: Difficulty = reachable free area / this, clipped to [0, 1] (bigger courses take longer
#: to search; the largest shipped courses reach about 0.9).
DIFFICULTY_AREA_M2 = 40_000.0

# Cell centres on a shape's edge count as outside (so edges that fall on cell centres,
# as at 1 m resolution, give walls at least as thick as asked).
_EPS = 1e-6
_FOUR = ndimage.generate_binary_structure(2, 1)


# --- data -----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TileType:
    """One catalog entry, tile frame, metres.

    Attributes:
        name: catalog name (without `` Lights``).
        kind: ``room`` or ``corridor``.
        footprint: (xmin, xmax, ymin, ymax) axis-aligned box.
        connections: float64 (K, 3) opening positions (x, y, z).
        guessed: the footprint was guessed, not measured.
    """

    name: str
    kind: str
    footprint: tuple[float, float, float, float]
    connections: np.ndarray
    guessed: bool


@dataclasses.dataclass(frozen=True)
class Include:
    """One ``<include>`` of a world file: name, type (URL-decoded, stripped) and pose."""

    name: str
    type: str
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float


@dataclasses.dataclass(frozen=True)
class Rect:
    """A rectangle in the world frame: centre (cx, cy), unit first axis (ux, uy), half
    extents hu along the first axis and hv along the second (perpendicular) one."""

    cx: float
    cy: float
    ux: float
    uy: float
    hu: float
    hv: float

    def corners(self) -> np.ndarray:
        """float64 (4, 2) corner points."""
        u = np.array([self.ux, self.uy])
        v = np.array([-self.uy, self.ux])
        c = np.array([self.cx, self.cy])
        return np.stack([c + su * self.hu * u + sv * self.hv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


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


@dataclasses.dataclass(frozen=True)
class DotCheck:
    """Result of checking a world's free space against its ``.dot`` tile graph.

    Attributes:
        tiles: tile vertices of the graph (the base station vertex 0 not counted).
        edges: edges of the graph (those touching vertex 0 are checked against the
            staging area).
        joined: edges whose two tiles are joined.
        failing: one ``"A -- B: reason"`` line per edge that is not joined.
        regions: distinct robot-reachable regions (4-connected cells where the robot disc
            fits, whole map) holding cells of the graph's tiles and of the staging area;
            compare with ``graph_components``.
        graph_components: connected components of the graph (a tile the graph leaves
            without edges is a component of its own).
        unlisted_joins: ``"A -- B"`` for tile pairs that the free space joins directly
            (same test as for edges) but the graph does not list: over-joins, mostly
            storeys stacked in one cell that overlap once projected to 2-D.
        tiles_not_in_graph: structural tiles of the world that are no vertex of the graph.
        split_tiles: tiles whose body (free rectangles) is not one robot-reachable piece
            inside the tile's own cells (or has no room for the robot at all).
        criterion: how "joined" is decided.
    """

    tiles: int
    edges: int
    joined: int
    failing: tuple[str, ...]
    regions: int
    graph_components: int
    unlisted_joins: tuple[str, ...]
    tiles_not_in_graph: tuple[str, ...]
    split_tiles: tuple[str, ...]
    criterion: str

    @property
    def ok(self) -> bool:
        """Every edge is joined and no tile is split."""
        return self.joined == self.edges and not self.split_tiles

    def as_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (what provenance records)."""
        return {
            "tiles": self.tiles,
            "edges": self.edges,
            "edges_joined": self.joined,
            "failing": list(self.failing),
            "regions": self.regions,
            "graph_components": self.graph_components,
            "unlisted_joins": list(self.unlisted_joins),
            "tiles_not_in_graph": list(self.tiles_not_in_graph),
            "split_tiles": list(self.split_tiles),
            "criterion": self.criterion,
        }


DOT_CRITERION = (
    "robot-reachable: cells where a disc of the robot radius fits, 4-connected; an edge "
    "A -- B is joined when one such region, restricted to the union of A's and B's own "
    "cells (free rectangles and opening carves), holds body cells (free rectangles) of "
    "both; vertex 0 (base station) is the staging area"
)


# --- reading --------------------------------------------------------------------------
def _read_bytes(path: Path, what: str, fix: str) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise AutosearchError(f"{what} {str(path)!r} not found: {fix}") from None
    except IsADirectoryError:
        raise AutosearchError(f"{what} {str(path)!r} is a folder: {fix}") from None
    except OSError as exc:
        raise AutosearchError(f"cannot read {what} {str(path)!r} ({exc.strerror}): {fix}") from None


def base_type(name: str) -> str:
    """The catalog name of a tile type: ``name`` without a trailing `` Lights``."""
    return name[: -len(LIGHTS_SUFFIX)] if name.endswith(LIGHTS_SUFFIX) else name


def load_catalog(path: str | os.PathLike) -> dict[str, TileType]:
    """Read ``tile_catalog.json``: {type name: TileType}. Raises ``AutosearchError`` on a
    missing, unreadable or malformed file, naming the entry and field at fault."""
    path = Path(path)
    return _parse_catalog(_read_bytes(path, "SubT tile catalog", _CATALOG_FIX), path)


_CATALOG_FIX = "pass the tile_catalog.json of the SubT worlds with --catalog"


def _parse_catalog(raw: bytes, path: Path) -> dict[str, TileType]:
    try:
        data = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AutosearchError(f"SubT tile catalog {str(path)!r} is not valid JSON ({exc}): pass an unmodified tile_catalog.json") from None
    tiles = data.get("tiles") if isinstance(data, dict) else None
    if not isinstance(tiles, dict):
        raise AutosearchError(f"SubT tile catalog {str(path)!r} has no 'tiles' object: pass an unmodified tile_catalog.json")
    out: dict[str, TileType] = {}
    for name, entry in tiles.items():
        where = f"SubT tile catalog {str(path)!r}, tile {name!r}"
        try:
            kind = entry["kind"]
            fp = entry["footprint_m"]
            box = tuple(float(fp[k]) for k in ("xmin", "xmax", "ymin", "ymax"))
            conns = np.asarray(entry["connections_xyz_m"], dtype=np.float64).reshape(-1, 3)
        except (KeyError, TypeError, ValueError):
            raise AutosearchError(
                f"{where}: needs 'kind', 'footprint_m' {{xmin, xmax, ymin, ymax}} and 'connections_xyz_m' [[x, y, z], ...]; fix the entry"
            ) from None
        if kind not in ("room", "corridor"):
            raise AutosearchError(f"{where}: kind must be 'room' or 'corridor', got {kind!r}")
        if not (all(math.isfinite(v) for v in box) and box[0] < box[1] and box[2] < box[3]) or not np.isfinite(conns).all():
            raise AutosearchError(f"{where}: footprint_m needs xmin < xmax and ymin < ymax, all finite, and finite connections")
        guessed = entry.get("footprint_source") == "guessed"
        out[name.strip()] = TileType(name.strip(), kind, box, conns, guessed)  # type: ignore[arg-type]
    return out


def parse_sdf(data: bytes, source: str = "<sdf>") -> list[Include]:
    """The ``<include>`` elements of a world file, in file order."""
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise AutosearchError(f"SubT world {source!r} is not valid XML ({exc}): pass an unmodified SubT world .sdf") from None
    includes = []
    for i, inc in enumerate(root.iter("include")):
        name = (inc.findtext("name") or "").strip()
        uri = inc.findtext("uri")
        label = f"include {i + 1}" + (f" ({name!r})" if name else "")
        if uri is None or not uri.strip():
            raise AutosearchError(f"SubT world {source!r}: {label} has no <uri>; every include needs one ending in its model name")
        type_name = urllib.parse.unquote(uri.strip().rstrip("/").rsplit("/", 1)[-1]).strip()
        pose_text = inc.findtext("pose")
        try:
            pose = [float(v) for v in pose_text.split()] if pose_text is not None else [0.0] * 6
        except ValueError:
            pose = []
        if len(pose) != 6 or not all(math.isfinite(v) for v in pose):
            raise AutosearchError(f"SubT world {source!r}: {label} has pose {pose_text!r}; give six numbers 'x y z roll pitch yaw'")
        includes.append(Include(name, type_name, *pose))
    if not includes:
        raise AutosearchError(f"SubT world {source!r} has no <include> elements: pass a SubT world .sdf (a list of tile includes)")
    return includes


_DOT_VERTEX = re.compile(r'^\s*(\d+)\s*\[\s*label\s*=\s*"([^"]*)"')
_DOT_EDGE = re.compile(r"^\s*(\d+)\s*--\s*(\d+)")


def parse_dot(path: str | os.PathLike) -> tuple[dict[int, str], list[tuple[int, int]]]:
    """Read a tile graph: ({vertex id: include name}, [(a, b), ...]).

    Vertices are labelled ``"N::Type::tile_N"``; vertex 0 is the base station and maps to
    ``STAGING_NAME``.
    """
    path = Path(path)
    raw = _read_bytes(path, "SubT tile graph", "pass the .dot file beside the world's .sdf")
    text = re.sub(r"/\*.*?\*/", "", raw.decode("utf-8", errors="replace"), flags=re.S)
    vertices: dict[int, str] = {}
    edges: list[tuple[int, int]] = []
    for line in text.splitlines():
        m = _DOT_VERTEX.match(line)
        if m:
            vid = int(m.group(1))
            parts = m.group(2).split("::")
            vertices[vid] = STAGING_NAME if vid == 0 else parts[-1].strip()
            continue
        m = _DOT_EDGE.match(line)
        if m:
            edges.append((int(m.group(1)), int(m.group(2))))
    if not edges and not vertices:
        raise AutosearchError(f"SubT tile graph {str(path)!r} has no vertices or edges: pass the .dot file written by tile_tsv.py")
    return vertices, edges


def _default_catalog(sdf_path: Path) -> Path:
    candidate = sdf_path.resolve().parent.parent / "tile_catalog.json"
    if not candidate.is_file():
        raise AutosearchError(
            f"no tile catalog for {str(sdf_path)!r}: looked for {str(candidate)!r}; pass the SubT tile_catalog.json with --catalog"
        )
    return candidate


# --- geometry -------------------------------------------------------------------------
def _family(type_name: str) -> str:
    return "urban" if type_name.startswith("Urban") else "tunnel"


def _box_rect(box: tuple[float, float, float, float], x: float, y: float, c: float, s: float) -> Rect | None:
    """Tile-frame box (xmin, xmax, ymin, ymax) placed at (x, y) with yaw (cos c, sin s)."""
    x0, x1, y0, y1 = box
    if x1 - x0 <= 2 * _EPS or y1 - y0 <= 2 * _EPS:
        return None
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    return Rect(x + c * mx - s * my, y + s * mx + c * my, c, s, (x1 - x0) / 2, (y1 - y0) / 2)


def _clip(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    return (max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3]))


def _place(inc: Include, tt: TileType, blocked: Sequence[bool], res: float) -> PlacedTile:
    """Free rectangles and carves of one tile (see the module docstring). Carves reach one
    cell (``res``) past the neighbour's half of the wall."""
    family = _family(tt.name)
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
                boxes.append(_clip((-h, h, lo, hi), inner))
            else:
                lo, hi = (cx, h) if cx < 0 else (-h, cx)
                boxes.append(_clip((lo, hi, -h, h), inner))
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

    free = [r for r in (_box_rect(b, inc.x, inc.y, c, sn) for b in boxes) if r is not None]
    carve_rects = [r for r in (_box_rect(b, inc.x, inc.y, c, sn) for b in carves) if r is not None]
    extent = _box_rect(ext, inc.x, inc.y, c, sn)
    assert extent is not None  # catalog boxes have positive size
    return PlacedTile(inc.name, inc.type, family, tt.kind, (inc.x, inc.y, inc.z, inc.yaw), free, carve_rects, openings, extent)


def _paint(mask: np.ndarray, rect: Rect, origin: tuple[float, float], res: float, offset: tuple[int, int] = (0, 0)) -> None:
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
    mask[r0:r1, c0:c1] |= (np.abs(a) < rect.hu - _EPS) & (np.abs(b) < rect.hv - _EPS)


def _bbox_cells(
    rects: Iterable[Rect], origin: tuple[float, float], res: float, shape: tuple[int, int]
) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1): the cells under the rectangles, one cell of slack, clipped to the grid."""
    pts = np.concatenate([r.corners() for r in rects])
    c0 = max(int(math.floor((pts[:, 0].min() - origin[0]) / res)) - 1, 0)
    c1 = min(int(math.ceil((pts[:, 0].max() - origin[0]) / res)) + 1, shape[1])
    r0 = max(int(math.floor((pts[:, 1].min() - origin[1]) / res)) - 1, 0)
    r1 = min(int(math.ceil((pts[:, 1].max() - origin[1]) / res)) + 1, shape[0])
    return r0, r1, c0, c1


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
            at_point = (dxy <= BLOCKER_XY_TOL_M) & (dxy <= nearest[None, :] + _SAME_POINT_M)
            blocked = (at_point & (dz >= BLOCKER_DZ_M[0]) & (dz <= BLOCKER_DZ_M[1])).any(axis=1)
        tiles.append(_place(inc, tt, blocked, resolution))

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


def _aabb(rect: Rect) -> tuple[float, float, float, float] | None:
    """(xmin, xmax, ymin, ymax) of a rectangle whose axes are the world's, else None."""
    if abs(rect.ux * rect.uy) > 1e-6:
        return None
    hx, hy = (rect.hu, rect.hv) if abs(rect.ux) > 0.5 else (rect.hv, rect.hu)
    return (rect.cx - hx, rect.cx + hx, rect.cy - hy, rect.cy + hy)


def _seams(tiles: Sequence[PlacedTile]) -> list[Rect]:
    """Walls between tiles whose extents overlap by a thin strip (at most ``SEAM_SLOP_M``
    deep): the footprints are measured on a 1 m lattice, and some tiles that reach into a
    neighbouring cell (service rooms) overlap the next tile by about a metre, which would
    join two tiles the wall keeps apart. The seam is the strip grown by half a wall on each
    side; openings are carved after the seams, so openings through them stay open. Deep
    overlaps (stacked storeys, the wide platforms) are left as they are. Only tiles whose
    yaw is a multiple of 90 degrees get seams."""
    boxes = [(i, b) for i, t in enumerate(tiles) if (b := _aabb(t.extent)) is not None]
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
            _paint(free, r, origin, res)
    wall = np.zeros(shape, dtype=bool)
    for r in layout.seams:
        _paint(wall, r, origin, res)
    free &= ~wall
    for t in layout.tiles:
        for r in t.carves:
            _paint(free, r, origin, res)
    wall[:] = False
    for b in layout.barriers:
        _paint(wall, _barrier_rect(b), origin, res)
    free &= ~wall
    return np.where(free, FREE, OCCUPIED).astype(GRID_DTYPE), origin


# --- dot check ------------------------------------------------------------------------
_Masks = tuple[tuple[int, int, int, int], np.ndarray, np.ndarray]


def _tile_masks(tiles: Sequence[PlacedTile], origin: tuple[float, float], res: float, shape: tuple[int, int]) -> list[_Masks]:
    """Per tile: its cell bbox (r0, r1, c0, c1), a bool mask of its own cells there (free
    rectangles and carves) and one of its body (free rectangles only)."""
    out = []
    for t in tiles:
        bb = _bbox_cells(t.rects, origin, res, shape)
        own = np.zeros((max(bb[1] - bb[0], 0), max(bb[3] - bb[2], 0)), dtype=bool)
        body = np.zeros_like(own)
        for rect in t.free:
            _paint(body, rect, origin, res, (bb[0], bb[2]))
        own |= body
        for rect in t.carves:
            _paint(own, rect, origin, res, (bb[0], bb[2]))
        out.append((bb, own, body))
    return out


def _body_pieces(fits: np.ndarray, m: _Masks) -> int:
    """Robot-reachable pieces (4-connected, inside the tile's own cells) that hold the
    tile's body: 1 for a whole tile, 0 if the robot fits nowhere in it."""
    (r0, r1, c0, c1), own, body = m
    sub = fits[r0:r1, c0:c1]
    local, _ = ndimage.label(own & sub, structure=_FOUR)
    ids = np.unique(local[body & sub])
    return int((ids > 0).sum())


def _joined(fits: np.ndarray, ma: _Masks, mb: _Masks) -> bool:
    """Whether one 4-connected region of ``fits`` restricted to the union of the two
    tiles' own cells holds body cells of both."""
    (a0, a1, a2, a3), a_own, a_body = ma
    (b0, b1, b2, b3), b_own, b_body = mb
    r0, r1, c0, c1 = min(a0, b0), max(a1, b1), min(a2, b2), max(a3, b3)
    own = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    A = np.zeros_like(own)
    B = np.zeros_like(own)
    own[a0 - r0 : a1 - r0, a2 - c0 : a3 - c0] |= a_own
    own[b0 - r0 : b1 - r0, b2 - c0 : b3 - c0] |= b_own
    A[a0 - r0 : a1 - r0, a2 - c0 : a3 - c0] = a_body
    B[b0 - r0 : b1 - r0, b2 - c0 : b3 - c0] = b_body
    sub = fits[r0:r1, c0:c1]
    own &= sub
    A &= own
    B &= own
    if not (A.any() and B.any()):
        return False
    local, _ = ndimage.label(own, structure=_FOUR)
    ia = np.unique(local[A])
    ib = np.unique(local[B])
    return bool(np.intersect1d(ia, ib).size)


def _graph_components(vertices: Iterable[int], edges: Sequence[tuple[int, int]]) -> int:
    parent = {v: v for v in vertices}
    for a, b in edges:
        parent.setdefault(a, a)
        parent.setdefault(b, b)

    def find(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in edges:
        parent[find(a)] = find(b)
    return len({find(v) for v in parent})


def _check_layout(
    grid: np.ndarray,
    res: float,
    origin: tuple[float, float],
    layout: Layout,
    vertices: dict[int, str],
    edges: Sequence[tuple[int, int]],
) -> DotCheck:
    fits = disc_fits(grid, ROBOT_RADIUS, res)
    labels, _ = ndimage.label(fits, structure=_FOUR)
    index = {t.name: i for i, t in enumerate(layout.tiles)}
    masks = _tile_masks(layout.tiles, origin, res, grid.shape)
    # the regions holding the graph's tiles' cells (global)
    regions: set[int] = set()
    for tname in vertices.values():
        if tname not in index:
            continue
        (r0, r1, c0, c1), _own, body = masks[index[tname]]
        ids = np.unique(labels[r0:r1, c0:c1][body])
        regions.update(int(i) for i in ids if i > 0)
    joined = 0
    failing = []
    listed: set[frozenset[int]] = set()
    for a, b in edges:
        na, nb = vertices.get(a), vertices.get(b)
        label = f"{na or a} -- {nb or b}"
        gone = [str(n or v) for n, v in ((na, a), (nb, b)) if n not in index]
        if gone:
            failing.append(f"{label}: {', '.join(gone)} not a tile of the world")
            continue
        ia, ib = index[na], index[nb]  # type: ignore[index]
        listed.add(frozenset((ia, ib)))
        if _joined(fits, masks[ia], masks[ib]):
            joined += 1
        else:
            failing.append(f"{label}: not joined")
    # tile pairs the graph does not list but the free space joins directly (e.g. storeys
    # stacked in one cell, which overlap once projected)
    bb = np.array([m[0] for m in masks]).reshape(-1, 4)
    near = (
        (bb[:, None, 0] <= bb[None, :, 1])
        & (bb[None, :, 0] <= bb[:, None, 1])
        & (bb[:, None, 2] <= bb[None, :, 3])
        & (bb[None, :, 2] <= bb[:, None, 3])
    )
    in_graph = set(vertices.values())
    unlisted = []
    for i, j in zip(*np.nonzero(np.triu(near, 1))):
        ti, tj = layout.tiles[i], layout.tiles[j]
        if frozenset((int(i), int(j))) in listed or ti.name not in in_graph or tj.name not in in_graph:
            continue
        if _joined(fits, masks[i], masks[j]):
            unlisted.append(f"{ti.name} -- {tj.name}")
    not_in_graph = tuple(t.name for t in layout.tiles if t.name not in in_graph and t is not layout.staging)
    split = tuple(t.name for t, m in zip(layout.tiles, masks) if _body_pieces(fits, m) != 1)
    tiles = sum(1 for v in vertices if v != 0)
    return DotCheck(
        tiles=tiles,
        edges=len(edges),
        joined=joined,
        failing=tuple(failing),
        regions=len(regions),
        graph_components=_graph_components(vertices, edges),
        unlisted_joins=tuple(unlisted),
        tiles_not_in_graph=not_in_graph,
        split_tiles=split,
        criterion=DOT_CRITERION,
    )


def check_dot(
    world_or_grid: World | np.ndarray,
    sdf_path: str | os.PathLike,
    dot_path: str | os.PathLike | None = None,
    *,
    catalog_path: str | os.PathLike | None = None,
    resolution: float | None = None,
    origin: tuple[float, float] | None = None,
) -> DotCheck:
    """Check that the free space of a world joins every pair of tiles its ``.dot`` graph
    joins (criterion: ``DOT_CRITERION``).

    Args:
        world_or_grid: a ``World`` imported from ``sdf_path``, or a uint8 (H, W) grid
            (0 free / 1 occupied, row 0 = lowest y) with ``resolution`` and ``origin``.
        sdf_path: the world file the grid was drawn from (gives each tile's cells).
        dot_path: the tile graph; default: the ``.dot`` beside ``sdf_path``.
        catalog_path: the tile catalog; default as for ``import_subt``.
    """
    if isinstance(world_or_grid, World):
        grid, res, org = world_or_grid.grid, world_or_grid.resolution, world_or_grid.origin
    else:
        grid = np.asarray(world_or_grid)
        if grid.ndim != 2 or resolution is None or origin is None:
            raise AutosearchError("check_dot: pass a World, or a 2-D grid with resolution= and origin=")
        res, org = float(resolution), (float(origin[0]), float(origin[1]))
    sdf_path = Path(sdf_path)
    dot_path = Path(dot_path) if dot_path is not None else sdf_path.with_suffix(".dot")
    catalog = load_catalog(catalog_path if catalog_path is not None else _default_catalog(sdf_path))
    raw = _read_bytes(sdf_path, "SubT world", "pass the path of a SubT world .sdf")
    layout = build_layout(parse_sdf(raw, str(sdf_path)), catalog, res, str(sdf_path))
    vertices, edges = parse_dot(dot_path)
    return _check_layout(grid, res, org, layout, vertices, edges)


# --- import ---------------------------------------------------------------------------
def _start(layout: Layout, grid: np.ndarray, res: float, origin: tuple[float, float]) -> tuple[tuple[float, float, float], str]:
    st = layout.staging
    if st is None:
        t = layout.tiles[0]
        return nearest_start(grid, res, origin, t.pose[0], t.pose[1], t.pose[3]), f"no staging area: {t.name}'s pose"
    x, y, _z, yaw = st.pose
    dx, dy = STAGING_SPAWN_M.get(st.type, (0.0, 0.0))
    sx, sy = x + math.cos(yaw) * dx - math.sin(yaw) * dy, y + math.sin(yaw) * dx + math.cos(yaw) * dy
    fits = disc_fits(grid, ROBOT_RADIUS + START_MARGIN, res)
    r, c = int(math.floor((sy - origin[1]) / res)), int(math.floor((sx - origin[0]) / res))
    what = f"staging area spawn point ({sx:g}, {sy:g})"
    if 0 <= r < grid.shape[0] and 0 <= c < grid.shape[1] and fits[r, c]:
        return (sx, sy, yaw), what
    own = np.zeros(grid.shape, dtype=bool)
    for rect in st.rects:
        _paint(own, rect, origin, res)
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
    """Import a SubT tile world (``.sdf``) as a ``World`` (see the module docstring).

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
    try:
        res = float(resolution)
    except (TypeError, ValueError):
        res = float("nan")
    if not (math.isfinite(res) and res > 0):
        raise AutosearchError(f"resolution must be a positive number of metres per cell, got {resolution!r}")
    raw = _read_bytes(sdf_path, "SubT world", "pass the path of a SubT world .sdf (e.g. subt/worlds/urban_circuit_01.sdf)")
    catalog_path = Path(catalog_path) if catalog_path is not None else _default_catalog(sdf_path)
    catalog_raw = _read_bytes(catalog_path, "SubT tile catalog", _CATALOG_FIX)
    catalog = _parse_catalog(catalog_raw, catalog_path)
    includes = parse_sdf(raw, str(sdf_path))
    layout = build_layout(includes, catalog, res, str(sdf_path))
    grid, origin = rasterise(layout, res, str(sdf_path))

    dot_path = sdf_path.with_suffix(".dot")
    dot: dict[str, Any] | None = None
    if dot_path.is_file():
        vertices, edges = parse_dot(dot_path)
        dot = _check_layout(grid, res, origin, layout, vertices, edges).as_dict()

    try:
        start, start_source = _start(layout, grid, res, origin)
    except AutosearchError:
        raise AutosearchError(
            f"SubT world {str(sdf_path)!r}: no cell at {res:g} m leaves room for the robot to start; "
            "check the catalog footprints or use a finer --resolution"
        ) from None
    name = name if name is not None else sdf_path.stem
    st_type = layout.staging.type if layout.staging is not None else ""
    families = [t.family for t in layout.tiles if t is not layout.staging]
    if st_type in STAGING_SPAWN_M:
        kind = "subt-urban" if _family(st_type) == "urban" else "subt-tunnel"
    else:
        kind = "subt-urban" if families.count("urban") >= families.count("tunnel") else "subt-tunnel"

    drawn = World(grid=grid, resolution=res, origin=origin, start=start, name=name, kind=kind)
    free_before = drawn.free_area_m2
    kept = keep_reachable(drawn)
    reachable = kept.free_area_m2

    openings = [o for t in layout.tiles for o in t.openings]
    approximate = [
        "wall meshes unavailable: tiles drawn from catalog footprints and openings",
        "interiors schematic: rooms are open boxes, corridors are bands from the tile origin to each axial opening",
        "floors projected: all z levels drawn on one 2-D map (stairs, ramps and shafts are flat floor)",
        f"walls {WALL_M:g} m thick between touching tiles; corridor bands at most "
        f"{2 * BAND_HALF_WIDTH_CAP_M['urban'] - WALL_M:g} m (urban) / "
        f"{2 * BAND_HALF_WIDTH_CAP_M['tunnel'] - WALL_M:g} m (tunnel) wide; side doors {2 * DOOR_HALF_WIDTH_M:g} m wide",
        f"blocked openings: {sum(o.blocked for o in openings)} of {len(openings)} closed by Tunnel Tile Blockers "
        "(no opening carved)",
    ]
    if layout.guessed_types:
        approximate.append("guessed footprints used for: " + ", ".join(layout.guessed_types))
    if layout.extended_types:
        approximate.append("footprints grown to contain their openings for: " + ", ".join(layout.extended_types))
    if layout.barriers:
        length, width = JERSEY_BARRIER_SIZE_M
        approximate.append(f"{len(layout.barriers)} Jersey barriers drawn as occupied {length:g} x {width:g} m boxes")
    if layout.tilted:
        approximate.append("roll and pitch ignored for: " + ", ".join(layout.tilted))
    if layout.seams:
        approximate.append(f"{len(layout.seams)} walls drawn where two tiles' footprints overlap by at most {SEAM_SLOP_M:g} m")
    if dot is not None and dot["unlisted_joins"]:
        approximate.append(
            f"{len(dot['unlisted_joins'])} tile pairs joined in 2-D that the .dot graph does not join "
            "(storeys stacked or overhanging at one place, projected): see dot_check.unlisted_joins"
        )
    provenance: dict[str, Any] = {
        "source": f"osrf/subt subt_ign/worlds/{sdf_path.name}",
        "licence": "Apache-2.0",
        "sha256": hashlib.sha256(raw).hexdigest(),
        "catalog_sha256": hashlib.sha256(catalog_raw).hexdigest(),
        "importer": "subt",
        "label": "SubT layouts, schematic interiors",
        "approximate": approximate,
        "tiles": sum(1 for t in layout.tiles if t is not layout.staging),
        "staging": st_type,
        "start": start_source,
        "openings": {
            "total": len(openings),
            "blocked": sum(o.blocked for o in openings),
            "open_ends": sum(not o.blocked and not o.matched for o in openings),
        },
        "artifacts": [{"type": a.type, "x": a.x, "y": a.y, "z": a.z} for a in layout.artifacts],
        "dot_check": dot,
        "free_m2_drawn": free_before,
        "free_m2_dropped": free_before - reachable,
        "difficulty": f"reachable free area / {DIFFICULTY_AREA_M2:g} m2, clipped to [0, 1]",
    }
    difficulty = float(min(1.0, reachable / DIFFICULTY_AREA_M2))
    return dataclasses.replace(kept, difficulty=round(difficulty, 4), provenance=provenance)
