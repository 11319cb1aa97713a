"""Tests of the SubT tile-world importer (toolkit/worldgen/subt/).

Hand-made worlds in tmp_path check the geometry rules against areas computed by hand;
the shipped osrf/subt worlds (read from ../shared/subt, skipped when absent) check the
import against each world's own .dot tile graph.
"""

from __future__ import annotations

import hashlib
import json
import math
import urllib.parse
from types import SimpleNamespace
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import FREE, OCCUPIED
from toolkit.worldgen.subt import check_dot, import_subt
from toolkit.worldgen.subt.catalog import TileType
from toolkit.worldgen.subt.importer import _world_kind
from toolkit.worldgen.subt.layout import _blocked_openings, _openings_outside_footprint
from toolkit.worldgen.subt.sdf import Include

SHARED = Path(__file__).resolve().parents[3] / "shared" / "subt"
WORLDS = SHARED / "worlds"
CATALOG = SHARED / "tile_catalog.json"
needs_shared = pytest.mark.skipif(not CATALOG.is_file() or not WORLDS.is_dir(), reason="shared SubT data not present")

SHIPPED = (
    [f"urban_circuit_practice_{i:02d}" for i in range(1, 4)]
    + [f"urban_circuit_{i:02d}" for i in range(1, 9)]
    + [f"tunnel_circuit_practice_{i:02d}" for i in range(1, 4)]
)

# --- a tiny hand-made world ---------------------------------------------------------
# "Test Room": a 20 m room, one opening on its +x side. "Test Corridor": a straight
# corridor, footprint x in [-4, 4], y in [-10, 10], openings at both ends. Neither name
# starts with "Urban", so both are tunnel-family tiles (band half-width cap 3 m).
TINY_CATALOG = {
    "tiles": {
        "Test Room": {
            "kind": "room",
            "footprint_m": {"xmin": -10.0, "xmax": 10.0, "ymin": -10.0, "ymax": 10.0},
            "connections_xyz_m": [[10.0, 0.0, 0.0]],
            "footprint_source": "measured",
        },
        "Test Corridor": {
            "kind": "corridor",
            "footprint_m": {"xmin": -4.0, "xmax": 4.0, "ymin": -10.0, "ymax": 10.0},
            "connections_xyz_m": [[0.0, 10.0, 0.0], [0.0, -10.0, 0.0]],
            "footprint_source": "guessed",
        },
    }
}
MODELS = "https://fuel.ignitionrobotics.org/1.0/OpenRobotics/models/"


def _include(name: str, model: str, pose: str) -> str:
    return f"<include><name>{name}</name><uri>{MODELS}{urllib.parse.quote(model)}</uri><pose>{pose}</pose></include>"


def _write_world(folder: Path, extra: str = "", corridor_yaw: float = math.pi / 2, dot: bool = True) -> Path:
    """worlds/tiny.sdf + tile_catalog.json in ``folder``: the room is the staging area at
    the origin; the corridor (tile_1) sits at (20, 0), turned by ``corridor_yaw``, so at
    90 degrees its -y opening meets the room's opening at (10, 0)."""
    (folder / "worlds").mkdir(exist_ok=True)
    (folder / "tile_catalog.json").write_text(json.dumps(TINY_CATALOG))
    body = _include("staging_area", "Test Room", "0 0 0 0 0 0") + _include(
        "tile_1", "Test Corridor", f"20 0 0 0 0 {corridor_yaw!r}"
    )
    sdf = folder / "worlds" / "tiny.sdf"
    sdf.write_text(f'<?xml version="1.0"?><sdf version="1.6"><world name="tiny">{body}{extra}</world></sdf>')
    if dot:
        sdf.with_suffix(".dot").write_text(
            'graph {\n  0 [label="0::base_station::BaseStation"];\n  1 [label="1::Test Corridor::tile_1"];\n  0 -- 1 [label=1];\n}\n'
        )
    return sdf


# Free area by hand (0.5 m cells; every edge below falls on a cell boundary):
#   room: footprint less half a 1 m wall all round: 19 x 19            = 361.0 m2
#   corridor band: half-width min(3 m cap, 4 m footprint) - 0.5 = 2.5, along the
#     corridor from -9.5 to 9.5 (footprint less half a wall): 19 x 5     =  95.0 m2
#   opening (10, 0), carved 2.5 m either side of the axis and 0.5 m wall + one 0.5 m
#     cell deep either side of x = 10: new cells x in [9.5, 10.5]: 1 x 5  =   5.0 m2
#   the corridor's far opening (30, 0), an open end: new cells x in [29.5, 31]: 1.5 x 5
#                                                                        =   7.5 m2
ROOM, BAND, JOIN, STUB = 361.0, 95.0, 5.0, 7.5


def test_tiny_world_free_area_by_hand(tmp_path):
    w = import_subt(_write_world(tmp_path))
    assert w.kind == "subt-tunnel"
    assert w.name == "tiny"
    assert w.free_area_m2 == pytest.approx(ROOM + BAND + JOIN + STUB)
    assert w.reachable_area_m2 == pytest.approx(ROOM + BAND + JOIN + STUB)
    assert w.start == (0.0, 0.0, 0.0)
    # frame: row 0 is the lowest y, origin = lower-left corner of the tiles' union less a 3 m margin
    assert w.origin == (-13.0, -13.0)
    assert w.grid[0].max() == OCCUPIED and w.grid[:, 0].max() == OCCUPIED

    def at(x, y):
        r, c = w.cell_of(x, y)
        return w.grid[r, c]

    assert at(0.0, 9.25) == FREE and at(0.0, 9.75) == OCCUPIED  # room wall at y = 9.5
    assert at(20.0, 2.25) == FREE and at(20.0, 2.75) == OCCUPIED  # corridor 5 m wide, along x
    assert at(10.0, 0.0) == FREE  # the opening is carved ...
    assert at(10.0, 5.0) == OCCUPIED  # ... and only the opening
    p = w.provenance
    assert p["tiles"] == 1
    assert p["dot_check"]["edges"] == 1 and p["dot_check"]["edges_joined"] == 1 and p["dot_check"]["failing"] == []
    assert p["free_m2_dropped"] == 0.0
    assert p["openings"] == {"total": 3, "blocked": 0, "open_ends": 1}
    assert p["sha256"] == hashlib.sha256((tmp_path / "worlds" / "tiny.sdf").read_bytes()).hexdigest()
    assert p["catalog_sha256"] == hashlib.sha256((tmp_path / "tile_catalog.json").read_bytes()).hexdigest()
    assert p["source"] == "osrf/subt subt_ign/worlds/tiny.sdf" and p["licence"] == "Apache-2.0" and p["importer"] == "subt"
    assert any("guessed footprints used for: Test Corridor" in a for a in p["approximate"])
    json.dumps(w.metadata())  # provenance is JSON-serialisable


def test_blocker_closes_the_opening_and_the_corridor_is_dropped(tmp_path):
    sdf = _write_world(tmp_path, _include("tile_2", "Tunnel Tile Blocker", "11 0 0 0 0 0"))
    w = import_subt(sdf)
    # no carve at (10, 0): the corridor (band + open-end stub) is cut off from the start
    assert w.provenance["free_m2_drawn"] == pytest.approx(ROOM + BAND + STUB)
    assert w.provenance["free_m2_dropped"] == pytest.approx(BAND + STUB)
    assert w.free_area_m2 == pytest.approx(ROOM)
    assert w.provenance["openings"]["blocked"] == 2  # the room's and the corridor's, at one point
    dot = w.provenance["dot_check"]
    assert dot["edges_joined"] == 0 and dot["failing"] == ["staging_area -- tile_1: not joined"]
    assert dot["regions"] == 2


def test_blocker_on_another_storey_leaves_the_opening_open(tmp_path):
    # 10 m above the opening: it closes that storey, not this one
    w = import_subt(_write_world(tmp_path, _include("tile_2", "Tunnel Tile Blocker", "11 0 10 0 0 0")))
    assert w.free_area_m2 == pytest.approx(ROOM + BAND + JOIN + STUB)
    assert w.provenance["openings"]["blocked"] == 0


def test_rotated_tile_any_yaw(tmp_path):
    # corridor at 45 degrees: no longer meets the room, so keep only the drawn area
    sdf = _write_world(tmp_path, corridor_yaw=math.pi / 4, dot=False)
    w = import_subt(sdf)
    drawn = w.provenance["free_m2_drawn"]
    # room + band + three open-end stubs (the corridor's two, each 2 x 5 m of which
    # 1.5 x 5 m lie beyond the band, and the room's, 1.5 x 5 m beyond the room);
    # rasterising the turned rectangles loses or gains a little along their edges
    assert drawn == pytest.approx(ROOM + BAND + 3 * STUB, rel=0.03)
    assert drawn != pytest.approx(ROOM + BAND + 3 * STUB, abs=1e-9)  # it is rasterised, not copied
    assert w.provenance["dot_check"] is None
    # the corridor no longer meets the room: only the room and its stub are kept
    assert w.free_area_m2 == pytest.approx(ROOM + STUB)

    from toolkit.worldgen.subt import build_layout, load_catalog, parse_sdf, rasterise

    layout = build_layout(parse_sdf(sdf.read_bytes()), load_catalog(tmp_path / "tile_catalog.json"))
    grid, origin = rasterise(layout, 0.5)

    def at(x, y):
        return grid[math.floor((y - origin[1]) / 0.5), math.floor((x - origin[0]) / 0.5)]

    d = 7.0 / math.sqrt(2)
    assert at(20 - d, 0 + d) == FREE and at(20 + d, 0 - d) == FREE  # along the turned axis
    assert at(20 + d, 0 + d) == OCCUPIED and at(20 - d, 0 - d) == OCCUPIED  # across it


def test_lights_variant_url_decoding_and_artifacts(tmp_path):
    sdf = _write_world(tmp_path, _include("gas_1", "Gas", "1.5 -2 0.5 0 0 0"))
    text = sdf.read_text().replace("Test%20Corridor<", "Test%20Corridor%20Lights<")
    sdf.write_text(text)
    w = import_subt(sdf)
    assert w.free_area_m2 == pytest.approx(ROOM + BAND + JOIN + STUB)  # same geometry as the plain tile
    assert w.provenance["artifacts"] == [{"type": "Gas", "x": 1.5, "y": -2.0, "z": 0.5}]


def test_jersey_barrier_is_a_small_occupied_box(tmp_path):
    # the model name ends in a space; a 4.0 x 0.6 m box centred on (0, 5): cell centres
    # strictly inside are 8 columns x 2 rows = 16 cells = 4 m2
    barrier = f"<include><name>barrier_0</name><pose>0 5 0 0 0 0</pose><uri> {MODELS}Jersey Barrier </uri></include>"
    w = import_subt(_write_world(tmp_path, barrier))
    assert w.free_area_m2 == pytest.approx(ROOM + BAND + JOIN + STUB - 4.0)
    r, c = w.cell_of(0.0, 5.0)
    assert w.grid[r, c] == OCCUPIED


def test_resolution_and_name(tmp_path):
    w = import_subt(_write_world(tmp_path), resolution=1.0, name="other")
    assert w.name == "other" and w.resolution == 1.0
    # at 1 m the room keeps the cells whose centres are strictly inside (-9.5, 9.5): 18 x 18
    assert w.free_area_m2 > 18 * 18
    assert w.provenance["dot_check"]["edges_joined"] == 1
    with pytest.raises(AutosearchError, match="resolution"):
        import_subt(_write_world(tmp_path), resolution=0.0)


def test_missing_tile_types_named_in_one_line(tmp_path):
    sdf = _write_world(tmp_path, _include("tile_3", "Urban Foo", "40 0 0 0 0 0") + _include("tile_4", "Bar Baz Lights", "60 0 0 0 0 0"))
    with pytest.raises(AutosearchError) as exc:
        import_subt(sdf)
    msg = str(exc.value)
    assert "'Urban Foo'" in msg and "'Bar Baz Lights'" in msg and "\n" not in msg


@pytest.mark.parametrize(
    "text, match",
    [
        ("<sdf><world><include><name>x</name>", "not valid XML"),
        ("<sdf><world></world></sdf>", "no <include>"),
        (f"<sdf><include><name>t</name><uri>{MODELS}Test%20Room</uri><pose>1 2</pose></include></sdf>", "six numbers"),
        ("<sdf><include><name>t</name></include></sdf>", "no <uri>"),
    ],
)
def test_malformed_sdf(tmp_path, text, match):
    _write_world(tmp_path)
    bad = tmp_path / "worlds" / "bad.sdf"
    bad.write_text(text)
    with pytest.raises(AutosearchError, match=match) as exc:
        import_subt(bad)
    assert "\n" not in str(exc.value)


def test_missing_files(tmp_path):
    with pytest.raises(AutosearchError, match="not found"):
        import_subt(tmp_path / "nope.sdf", catalog_path=tmp_path / "cat.json")
    sdf = _write_world(tmp_path)
    (tmp_path / "tile_catalog.json").unlink()
    with pytest.raises(AutosearchError, match="--catalog"):
        import_subt(sdf)
    (tmp_path / "cat.json").write_text("{not json")
    with pytest.raises(AutosearchError, match="not valid JSON"):
        import_subt(sdf, catalog_path=tmp_path / "cat.json")


def test_check_dot_on_a_grid_fails_where_walls_are(tmp_path):
    sdf = _write_world(tmp_path)
    w = import_subt(sdf)
    assert check_dot(w, sdf).ok
    walled = np.array(w.grid)
    walled[:, w.cell_of(10.0, 0.0)[1]] = OCCUPIED  # wall the opening up again
    result = check_dot(walled, sdf, resolution=w.resolution, origin=w.origin)
    assert (result.edges, result.joined, result.ok) == (1, 0, False)
    assert result.failing == ("staging_area -- tile_1: not joined",)


# --- the shipped worlds -----------------------------------------------------------------
_cache: dict[str, object] = {}


def _shipped(name: str):
    if name not in _cache:
        _cache[name] = import_subt(WORLDS / f"{name}.sdf", CATALOG)
    return _cache[name]


def _sdf_facts(name: str) -> tuple[int, np.ndarray, int]:
    """From the file itself: tile includes (named tile_N, not blockers), their (x, y), and
    the number of edges of the .dot graph."""
    root = ET.parse(WORLDS / f"{name}.sdf").getroot()
    poses = []
    for inc in root.iter("include"):
        model = urllib.parse.unquote(inc.findtext("uri").strip().rsplit("/", 1)[-1]).strip()
        if inc.findtext("name").strip().startswith("tile_") and model != "Tunnel Tile Blocker":
            poses.append([float(v) for v in inc.findtext("pose").split()[:2]])
    edges = sum(1 for line in (WORLDS / f"{name}.dot").read_text().splitlines() if " -- " in line and "/*" not in line.split("--")[0])
    return len(poses), np.array(poses), edges


@needs_shared
@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_world_imports_and_joins_its_dot_graph(name):
    w = _shipped(name)
    dot = w.provenance["dot_check"]
    n_tiles, poses, n_edges = _sdf_facts(name)
    assert dot["edges"] == n_edges > 0
    assert dot["edges_joined"] == dot["edges"], dot["failing"]
    assert dot["failing"] == [] and dot["split_tiles"] == [] and dot["tiles_not_in_graph"] == []
    assert dot["regions"] == dot["graph_components"]
    assert w.provenance["tiles"] == n_tiles == dot["tiles"]
    # the start is in the staging area and inside the reachable region
    r, c = w.cell_of(w.start[0], w.start[1])
    assert w.reachable[r, c] and w.start_fits[r, c]
    # every free cell is reachable-free (keep_reachable ran)
    assert np.array_equal(w.grid == FREE, w.reachable_free)
    # the world's extent holds every tile pose
    x0, y0 = w.origin
    x1, y1 = x0 + w.size_m[0], y0 + w.size_m[1]
    assert (poses[:, 0] > x0).all() and (poses[:, 0] < x1).all() and (poses[:, 1] > y0).all() and (poses[:, 1] < y1).all()
    assert w.kind == ("subt-tunnel" if name.startswith("tunnel") else "subt-urban")
    assert w.provenance["sha256"] == hashlib.sha256((WORLDS / f"{name}.sdf").read_bytes()).hexdigest()
    assert 0.0 < w.difficulty <= 1.0


@needs_shared
def test_known_facts_of_two_courses():
    w = _shipped("urban_circuit_practice_03")
    # 29 tiles, 31 graph edges, 4 blockers each closing one opening on the course's
    # edge; start at the urban spawn point (6, 27) of the starting area; 20 artifacts
    assert w.provenance["tiles"] == 29 and w.provenance["dot_check"]["edges"] == 31
    assert w.provenance["openings"]["blocked"] == 4
    assert w.start == (6.0, 27.0, 0.0)
    assert len(w.provenance["artifacts"]) == 20
    assert {a["type"] for a in w.provenance["artifacts"]} == {
        "Rescue Randy Sitting", "Vent", "Gas", "JanSport Backpack Red", "Samsung J8 Black"
    }
    t = _shipped("tunnel_circuit_practice_01")
    assert t.provenance["tiles"] == 252 and t.provenance["dot_check"]["edges"] == 309
    assert t.start == (0.0, 0.0, 0.0)
    # a straight tunnel (tile_18, Tunnel Tile 5 at (120, 160), yaw 270: along x) is 5 m
    # wide: 10 free cells across it at 0.5 m
    r, c = t.cell_of(125.0, 160.0)
    column = t.grid[r - 10 : r + 10, c]
    assert np.count_nonzero(column == FREE) == 10


@needs_shared
def test_urban_circuit_02_is_one_region():
    # Its blockers stand on one storey of cells with two storeys; closing every opening
    # near a blocker regardless of z splits this world (the README's two regions).
    w = _shipped("urban_circuit_02")
    assert w.provenance["dot_check"]["regions"] == 1
    assert w.provenance["free_m2_dropped"] == 0.0


@needs_shared
def test_import_is_deterministic():
    a = import_subt(WORLDS / "urban_circuit_01.sdf")
    b = import_subt(WORLDS / "urban_circuit_01.sdf")
    assert a.checksum == b.checksum and a.metadata() == b.metadata()


# --- blockers and footprints of build_layout, on literal tiles ------------------------
def _tile_type(name: str, connections: list[list[float]], footprint=(-4.0, 4.0, -10.0, 10.0)) -> TileType:
    return TileType(name, "corridor", footprint, np.array(connections, dtype=np.float64).reshape(-1, 3), False)


def _inc(name: str, type_: str, x: float, y: float, z: float, yaw: float = 0.0) -> Include:
    return Include(name, type_, x, y, z, 0.0, 0.0, yaw)


def test_a_blocker_closes_only_the_nearest_opening_point_of_its_storey():
    blocker = _inc("b", "Tunnel Tile Blocker", 0.0, 0.0, 0.0)
    # Tile a at the origin: openings 1 m and 3 m east of the blocker (both within the
    # 4.5 m tolerance) and one 1 m east but 5 m below (outside the -1..3.5 m band).
    a = (_inc("a", "A", 0.0, 0.0, 0.0), _tile_type("A", [[1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [1.0, 0.0, -5.0]]))
    # Only the nearest point (1 m, within 0.5 m of it) on the blocker's storey is closed.
    (closed,) = _blocked_openings([a], [blocker])
    assert closed.tolist() == [True, False, False]
    # Tile b at (0, -2) turned 90 degrees: its opening (2, 0) lands on the blocker at
    # (0, 0), which is now the nearest point; tile a's openings 1 m away stay open.
    b = (_inc("b1", "B", 0.0, -2.0, 0.0, math.pi / 2), _tile_type("B", [[2.0, 0.0, 0.0]]))
    closed_a, closed_b = _blocked_openings([a, b], [blocker])
    assert closed_a.tolist() == [False, False, False]
    assert closed_b.tolist() == [True]
    # No blockers: nothing closed.
    assert _blocked_openings([a], [])[0].tolist() == [False, False, False]


def test_openings_outside_footprint():
    # Footprint x in [-4, 4], y in [-10, 10].
    assert not _openings_outside_footprint(_tile_type("in", [[0.0, 10.0, 0.0], [4.0, 0.0, 0.0]]))
    assert _openings_outside_footprint(_tile_type("past y", [[0.0, 10.5, 0.0]]))
    assert _openings_outside_footprint(_tile_type("past x", [[-4.5, 0.0, 0.0]]))
    assert not _openings_outside_footprint(_tile_type("none", []))


def test_world_kind_from_the_staging_area_else_the_most_tiles():
    # Tiles only need a family and the staging area a type: literal stand-ins.
    def layout(staging_type, families):
        staging = None if staging_type is None else SimpleNamespace(type=staging_type, family="tunnel")
        tiles = [SimpleNamespace(family=f) for f in families] + ([staging] if staging else [])
        return SimpleNamespace(staging=staging, tiles=tiles)

    # A known staging area decides, whatever the tiles: "subt_tunnel_staging_area" is
    # tunnel family (its name does not start with "Urban").
    assert _world_kind(layout("subt_tunnel_staging_area", ["urban"] * 3)) == "subt-tunnel"
    assert _world_kind(layout("Urban Starting Area", ["tunnel"] * 3)) == "subt-urban"
    # Otherwise the majority of the tiles; a tie is urban, and the (tunnel-family)
    # staging area is not counted, else the second would be tunnel.
    assert _world_kind(layout(None, ["tunnel", "tunnel", "urban"])) == "subt-tunnel"
    assert _world_kind(layout("Test Room", ["tunnel", "urban"])) == "subt-urban"
