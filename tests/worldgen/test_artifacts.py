"""Artifacts of worlds: the SubT importer against the .sdf includes, procedural placement,
the bank format (version 2, and version 1 banks still loading), checks and previews."""

import json
import re
from collections import Counter

import h5py
import numpy as np
import pytest

from tests.conftest import REPO
from toolkit.errors import AutosearchError
from toolkit.worldgen import artifact_sites
from toolkit.worldgen.artifact_sites import MIN_SPACING_M, ROOM_WEIGHT, corridor_cells, place_artifacts, sight_openings
from toolkit.worldgen.artifacts import TUNNEL_TYPES, URBAN_TYPES, Artifact
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.defaults import SUBT_WORLDS
from toolkit.worldgen.subt import import_subt
from toolkit.worldgen.tunnel import TunnelGenerator
from toolkit.worldgen.urban import UrbanGenerator
from toolkit.worldgen.world import World

# The seven artifact model names of the SubT worlds, written out here rather than taken
# from the toolkit, so the count below does not share the importer's list.
SDF_ARTIFACTS = {"Rescue Randy Sitting", "JanSport Backpack Red", "Samsung J8 Black",
                 "Black and Decker Cordless Drill", "Fire Extinguisher", "Vent", "Gas"}
_URI = re.compile(r"<uri>\s*[^<]*/([^/<]+?)\s*</uri>")


def sdf_artifact_counts(path) -> Counter:
    """Artifact includes per model name, read from the world file's <uri> text."""
    return Counter(m for m in _URI.findall(path.read_text()) if m in SDF_ARTIFACTS)


def test_shipped_subt_bank_keeps_every_sdf_artifact(shared_dir):
    index = {e["name"]: e for e in WorldBank.index(REPO / "data/worlds/subt.h5")}
    for name in SUBT_WORLDS:
        want = sdf_artifact_counts(shared_dir / "subt/worlds" / f"{name}.sdf")
        got = Counter(a["type"] for a in index[name]["artifacts"])
        assert got == want and sum(want.values()) == 20, name
    # urban_circuit_practice_03 as the brief counts it: 5 survivors, 4 vents, 4 gas,
    # 4 backpacks, 3 phones
    assert sdf_artifact_counts(shared_dir / "subt/worlds/urban_circuit_practice_03.sdf") == {
        "Rescue Randy Sitting": 5, "Vent": 4, "Gas": 4, "JanSport Backpack Red": 4, "Samsung J8 Black": 3}


def test_import_places_artifacts_on_seeable_cells(shared_dir):
    w = import_subt(shared_dir / "subt/worlds/urban_circuit_05.sdf")
    assert len(w.artifacts) == 20
    placement = w.provenance["artifact_placement"]
    assert placement["kept"] == 20 and not placement["dropped"]
    # two vents stand off the schematic free space: 0.5 m and 5.5 m away
    assert sorted(m["distance_m"] for m in placement["moved"]) == [0.5, 5.5]
    seeable = w.reachable_free
    for a in w.artifacts:
        r, c = w.cell_of(a.x, a.y)
        assert seeable[r, c], a
    # an artifact already on free space keeps its position (the first include: backpack_1)
    assert w.artifacts[0] == Artifact("JanSport Backpack Red", -121.0, -20.0)


def _corridor_world():
    """A 3 m corridor along x (rows 10..15), 60 m long, closed at the left end (a dead
    end) and opening into a 20 x 20 m room at the right."""
    g = np.ones((60, 180), np.uint8)
    g[10:16, 2:120] = 0
    g[5:45, 120:160] = 0
    return World(g, 0.5, (0.0, 0.0), (20.0, 6.5, 0.0), name="corridor")


def test_sight_openings_tell_corridors_dead_ends_and_open_space():
    w = _corridor_world()
    o = sight_openings(w.grid, w.resolution)
    assert o[12, 60] == 2  # mid-corridor: both ways along it
    assert o[12, 3] == 1  # the dead end's closed end: one way out
    assert o[25, 140] == 0  # room centre: every 6 m ray is free (no run boundary)
    assert o[44, 121] == 1  # room corner: one quarter of the rays
    cells = corridor_cells(w)
    assert cells[12, 60] and not cells[12, 3] and not cells[25, 140]


def test_artifacts_prefer_rooms_and_dead_ends_by_the_stated_weight():
    w = _corridor_world()
    reach = w.reachable
    corr = corridor_cells(w)[reach].sum()
    other = reach.sum() - corr
    expect = ROOM_WEIGHT * other / (ROOM_WEIGHT * other + corr)  # P(an artifact off the corridor)
    rng = np.random.default_rng(0)
    hits = 0
    draws = 600
    corr_mask = corridor_cells(w)
    for _ in range(draws):
        (a,) = place_artifacts(w, rng, URBAN_TYPES, count=1)
        r, c = w.cell_of(a.x, a.y)
        assert reach[r, c]
        hits += not corr_mask[r, c]
    # binomial standard deviation at 600 draws is under 0.021
    assert abs(hits / draws - expect) < 0.07
    assert expect > other / reach.sum() + 0.1  # the weighting moves them well off the corridor


def test_procedural_artifacts_are_seeded_spaced_and_of_the_kinds_types():
    gen = UrbanGenerator.from_difficulty(0.5, 100.0)
    a, b = gen.generate(3), gen.generate(3)
    assert a.artifacts == b.artifacts and len(a.artifacts) >= 1
    assert {x.type for x in a.artifacts} <= set(URBAN_TYPES)
    assert a.provenance["artifacts"]["count"] == len(a.artifacts)
    t = TunnelGenerator.from_difficulty(0.5, 200.0).generate(5)
    assert {x.type for x in t.artifacts} <= set(TUNNEL_TYPES)
    big = UrbanGenerator.from_difficulty(0.3, 300.0).generate(1)
    n = len(big.artifacts)
    expect = big.reachable_area_m2 / artifact_sites.AREA_PER_ARTIFACT_M2
    assert 0.75 * expect - 1 <= n <= 1.25 * expect + 1
    xy = np.array([(x.x, x.y) for x in big.artifacts])
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= MIN_SPACING_M
    # every type appears about equally often (in turn, then shuffled)
    counts = Counter(x.type for x in big.artifacts)
    assert set(counts) == set(URBAN_TYPES) and max(counts.values()) - min(counts.values()) <= 1


def test_artifact_stream_leaves_the_layout_alone(monkeypatch):
    gen = TunnelGenerator.from_difficulty(0.4, 100.0)
    with_artifacts = gen.generate(11)
    monkeypatch.setattr("toolkit.worldgen.procedural.place_artifacts", lambda *a, **k: ())
    without = gen.generate(11)
    assert without.artifacts == () and with_artifacts.artifacts
    assert np.array_equal(with_artifacts.grid, without.grid) and with_artifacts.start == without.start


def _room(artifacts=()):
    g = np.ones((20, 30), np.uint8)
    g[1:-1, 1:-1] = 0
    g[10, 5:10] = 1
    return World(g, 0.5, (0.0, 0.0), (2.25, 4.25, 0.0), name="room", artifacts=artifacts)


def test_bank_round_trip_and_version_1_banks_load(tmp_path):
    arts = (Artifact("Vent", 5.25, 2.25), Artifact("Gas", 10.25, 7.75))
    path = tmp_path / "bank.h5"
    WorldBank([_room(arts)]).save(path)
    assert WorldBank.load(path)[0].artifacts == arts
    assert WorldBank.index(path)[0]["artifacts"] == [a.as_dict() for a in arts]
    with h5py.File(path, "r") as fh:
        assert fh.attrs["format_version"] == 2
    # a bank as version 1 wrote it: no artifacts anywhere
    with h5py.File(path, "a") as fh:
        fh.attrs["format_version"] = 1
        index = json.loads(fh.attrs["index"])
        for e in index:
            del e["artifacts"]
        fh.attrs["index"] = json.dumps(index, sort_keys=True)
        meta = json.loads(fh["worlds/000000"].attrs["meta"])
        del meta["artifacts"]
        fh["worlds/000000"].attrs["meta"] = json.dumps(meta, sort_keys=True)
    (old,) = WorldBank.load(path)
    assert old.artifacts == () and np.array_equal(old.grid, _room().grid)


def test_bad_artifacts_are_refused_in_one_line():
    with pytest.raises(AutosearchError, match="not on a free cell") as e:
        _room((Artifact("Vent", 3.25, 5.25),))  # cell (10, 6): the inner wall
    assert "\n" not in str(e.value)
    with pytest.raises(AutosearchError, match="unknown type 'Chair'"):
        _room((Artifact("Chair", 5.25, 2.25),))
    with pytest.raises(AutosearchError, match="finite x and y"):
        _room(({"type": "Gas", "x": float("nan"), "y": 1.0},))
    with pytest.raises(AutosearchError, match="not on a free cell"):
        _room((Artifact("Gas", 100.0, 1.0),))  # outside the grid


def test_preview_draws_a_marker_per_artifact_type():
    from matplotlib.figure import Figure

    from toolkit.worldgen.preview import draw_world

    ax = Figure().subplots()
    draw_world(ax, _room((Artifact("Vent", 5.25, 2.25), Artifact("Vent", 10.25, 2.25), Artifact("Gas", 10.25, 7.75))))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["vent (2)", "gas (1)"]


def test_worlds_command_lists_artifact_counts():
    from typer.testing import CliRunner

    from cli import app

    r = CliRunner().invoke(app, ["worlds", str(REPO / "data/worlds/subt.h5")], terminal_width=250)
    assert r.exit_code == 0, r.output
    assert "artifacts" in r.stdout
    row = next(line for line in r.stdout.splitlines() if "urban_circuit_practice_03" in line)
    assert re.search(r"│\s+20\s+│", row), row
