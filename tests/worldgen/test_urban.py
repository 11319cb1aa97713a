"""Tests of the procedural urban generator (toolkit/worldgen/urban.py)."""

from __future__ import annotations

import dataclasses
import functools
import json
import math

import numpy as np
import pytest
from scipy import ndimage

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import FREE
from toolkit.worldgen.procedural import passage_cells
from toolkit.worldgen.urban import REACHABLE_FRACTION_RANGE, UrbanGenerator


@functools.cache
def _pair(size: float, difficulty: float, seed: int, resolution: float = 0.5):
    """(world, layout of the attempt that made it)."""
    gen = UrbanGenerator.from_difficulty(difficulty, size, resolution)
    world = gen.generate(seed)
    return world, gen.layout(seed, world.provenance["attempt"])


def _cells_inside(rect, res):
    """Row and column slices of the cells whose centres lie inside a metre rectangle."""
    x0, y0, x1, y1 = rect
    return (slice(math.ceil(y0 / res - 1e-9), math.floor(y1 / res + 1e-9)),
            slice(math.ceil(x0 / res - 1e-9), math.floor(x1 / res + 1e-9)))


def test_same_seed_gives_identical_world():
    gen = UrbanGenerator.from_difficulty(0.5, 200.0)
    a, b = gen.generate(5), gen.generate(5)
    assert a.grid.tobytes() == b.grid.tobytes()
    assert a.start == b.start
    assert UrbanGenerator.from_difficulty(0.5, 200.0).generate(5).checksum == a.checksum


def test_different_seeds_give_different_worlds():
    gen = UrbanGenerator.from_difficulty(0.5, 200.0)
    assert len({gen.generate(s).checksum for s in range(4)}) == 4


def test_world_fields_and_provenance():
    world, _ = _pair(300.0, 1.0, 0)
    gen = UrbanGenerator.from_difficulty(1.0, 300.0)
    assert world.kind == "urban"
    assert world.difficulty == 1.0
    assert world.name == "urban-0"
    assert world.shape == (600, 600)
    prov = world.provenance
    assert prov["generator"] == "urban"
    assert prov["seed"] == 0
    assert prov["difficulty"] == 1.0
    assert prov["params"] == gen.params()
    assert set(prov["params"]) == {f.name for f in dataclasses.fields(UrbanGenerator)} - {"difficulty"}
    json.dumps(prov)
    rebuilt = UrbanGenerator(**prov["params"], difficulty=prov["difficulty"]).generate(prov["seed"])
    assert rebuilt.grid.tobytes() == world.grid.tobytes()


@pytest.mark.parametrize("size,difficulty,seed", [(100.0, 0.0, 0), (200.0, 0.5, 1), (300.0, 1.0, 2), (40.0, 1.0, 3)])
def test_free_space_is_one_reachable_region(size, difficulty, seed):
    world, _ = _pair(size, difficulty, seed)
    free = world.grid == FREE
    _, n = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    assert n == 1
    assert np.array_equal(world.reachable_free, free)
    r, c = world.cell_of(world.start[0], world.start[1])
    assert world.reachable[r, c] and world.start_fits[r, c]


@pytest.mark.parametrize("size", [100.0, 200.0, 300.0])
@pytest.mark.parametrize("difficulty", [0.0, 0.5, 1.0])
def test_reachable_area_in_documented_range(size, difficulty):
    lo, hi = REACHABLE_FRACTION_RANGE
    assert (lo, hi) == (0.18, 0.42)
    for seed in (0, 1):
        frac = _pair(size, difficulty, seed)[0].reachable_area_m2 / size**2
        assert lo <= frac <= hi, (size, difficulty, seed, frac)


@pytest.mark.parametrize("size,difficulty,seed", [(300.0, 0.0, 0), (300.0, 1.0, 1), (100.0, 0.5, 2), (40.0, 1.0, 0)])
def test_robot_reaches_every_room_through_doors_of_at_least_1_m(size, difficulty, seed):
    world, plan = _pair(size, difficulty, seed)
    res = world.resolution
    kinds = {k for _, k in plan.rooms}
    assert {"room", "corridor"} <= kinds
    # Every room, hall, corridor and stairwell has cells the robot's centre can reach.
    for rect, kind in plan.rooms:
        assert world.reachable[_cells_inside(rect, res)].any(), (kind, rect)
    # Every doorway is at least 1 m wide, free in the grid, and the robot passes it:
    # the cell at its middle is reachable and the opening is passage_cells() wide.
    need = passage_cells(res)
    assert need == 3
    for (x0, y0, x1, y1), axis in plan.doors:
        width = (x1 - x0) if axis == 0 else (y1 - y0)
        assert width >= 1.0
        mid_r, mid_c = world.cell_of((x0 + x1) / 2, (y0 + y1) / 2)
        assert world.reachable[mid_r, mid_c], ((x0, y0, x1, y1), axis)
        cells = world.grid[_cells_inside((x0, y0, x1, y1), res)]
        assert (cells == FREE).all()
        assert cells.shape[1 - axis] >= need


def test_several_buildings_joined_outdoors():
    for size in (100.0, 300.0):
        world, plan = _pair(size, 0.5, 1)
        assert len(plan.buildings) >= 3
        assert len(plan.passages) >= len(plan.buildings)
        # Every building has floor the robot reaches from the start.
        for b in plan.buildings:
            assert world.reachable[_cells_inside(b, world.resolution)].any()


def test_stairwells_are_dead_ends_with_a_divider():
    world, plan = _pair(300.0, 1.0, 0)
    stairs = [r for r, k in plan.rooms if k == "stairwell"]
    assert len(stairs) >= 3
    doors = [d for d, _ in plan.doors]
    dividers = plan.solids
    for x0, y0, x1, y1 in stairs:
        # Exactly one doorway opens into a stairwell: it overlaps the stairwell grown
        # by its 0.5 m walls.
        touching = [d for d in doors if d[0] < x1 + 0.5 and d[2] > x0 - 0.5 and d[1] < y1 + 0.5 and d[3] > y0 - 0.5]
        assert len(touching) == 1, ((x0, y0, x1, y1), touching)
        assert world.reachable[_cells_inside((x0, y0, x1, y1), world.resolution)].any()
    # Stairwells 5 m or more deep have a divider wall inside (the U).
    deep = [r for r in stairs if min(r[2] - r[0], r[3] - r[1]) >= 5.0]
    assert deep
    for x0, y0, x1, y1 in deep:
        assert any(x0 <= s[0] and s[2] <= x1 and y0 <= s[1] and s[3] <= y1 for s in dividers)


def test_knobs_follow_difficulty_monotonically():
    gens = [UrbanGenerator.from_difficulty(d, 300.0) for d in np.linspace(0, 1, 6)]
    for a, b in zip(gens, gens[1:]):
        assert b.clutter_density > a.clutter_density
        assert b.corridor_width_m < a.corridor_width_m
        assert b.room_max_m < a.room_max_m
        assert b.extra_door_probability > a.extra_door_probability
        assert b.stairwell_probability > a.stairwell_probability
        assert b.entrances_max >= a.entrances_max
        assert b.door_width_m <= a.door_width_m and b.door_width_m >= 1.5
    assert gens[0].clutter_density == 0.0


def test_harder_worlds_have_more_rooms_and_clutter():
    def counts(d):
        plans = [UrbanGenerator.from_difficulty(d, 300.0).layout(s) for s in range(3)]
        rooms = np.mean([sum(k == "room" for _, k in p.rooms) for p in plans])
        solids = np.mean([len(p.solids) for p in plans])
        return rooms, solids

    easy, hard = counts(0.0), counts(1.0)
    assert hard[0] > 1.5 * easy[0]
    assert hard[1] > 2.0 * easy[1]


def test_other_resolutions_keep_rooms_reachable():
    for res in (0.25, 1.0):
        gen = UrbanGenerator.from_difficulty(0.5, 100.0, resolution=res)
        world = gen.generate(0)
        plan = gen.layout(0, world.provenance["attempt"])
        assert world.shape == (round(100 / res),) * 2
        assert np.array_equal(world.reachable_free, world.grid == FREE)
        for rect, kind in plan.rooms:
            assert world.reachable[_cells_inside(rect, res)].any(), (res, kind, rect)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"difficulty": -0.01, "size_m": 100.0}, r"difficulty must be a number in \[0, 1\]"),
        ({"difficulty": 2.0, "size_m": 100.0}, r"difficulty must be a number in \[0, 1\]"),
        ({"difficulty": 0.5, "size_m": 30.0}, r"between 40 and 300 m"),
        ({"difficulty": 0.5, "size_m": 400.0}, r"between 40 and 300 m"),
        ({"difficulty": 0.5, "size_m": 100.0, "resolution": 0.0}, r"resolution must be in \(0, 1\]"),
        ({"difficulty": 0.5, "size_m": 100.0, "resolution": -1.0}, r"resolution must be in \(0, 1\]"),
    ],
)
def test_bad_arguments_raise_one_line_errors(kwargs, match):
    with pytest.raises(AutosearchError, match=match) as info:
        UrbanGenerator.from_difficulty(**kwargs)
    assert "\n" not in str(info.value)


def test_bad_knobs_and_seeds_raise():
    with pytest.raises(AutosearchError, match="door_width_m must be between 1 and"):
        UrbanGenerator(door_width_m=0.8)
    with pytest.raises(AutosearchError, match="corridor_width_m must be between 1.5 and 5 m"):
        UrbanGenerator(corridor_width_m=1.0)
    with pytest.raises(AutosearchError, match=r"clutter_density must be between 0 and 20"):
        UrbanGenerator(clutter_density=-1.0)
    with pytest.raises(AutosearchError, match="seed must be a non-negative integer"):
        UrbanGenerator().generate(-3)
