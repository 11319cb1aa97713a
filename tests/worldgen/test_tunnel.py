"""Tests of the procedural tunnel generator (toolkit/worldgen/tunnel.py)."""

from __future__ import annotations

import dataclasses
import functools
import json
import math

import numpy as np
import pytest
from scipy import ndimage
from skimage.morphology import skeletonize

from toolkit.errors import AutosearchError
from toolkit.worldgen.constants import FREE
from toolkit.worldgen.tunnel import (
    REACHABLE_FRACTION_RANGE,
    TunnelGenerator,
    _arc_length,
    _Lattice,
    _widen_towards,
)


@functools.cache
def _world(size: float, difficulty: float, seed: int, resolution: float = 0.5):
    return TunnelGenerator.from_difficulty(difficulty, size, resolution).generate(seed)


def test_same_seed_gives_identical_world():
    gen = TunnelGenerator.from_difficulty(0.5, 200.0)
    a, b = gen.generate(3), gen.generate(3)
    assert a.grid.tobytes() == b.grid.tobytes()
    assert a.start == b.start
    assert a.checksum == b.checksum
    # A generator rebuilt from its knobs gives the same world too.
    again = TunnelGenerator.from_difficulty(0.5, 200.0).generate(3)
    assert again.grid.tobytes() == a.grid.tobytes()


def test_different_seeds_give_different_worlds():
    gen = TunnelGenerator.from_difficulty(0.5, 200.0)
    grids = {gen.generate(s).checksum for s in range(4)}
    assert len(grids) == 4


def test_world_fields_and_provenance():
    world = _world(300.0, 0.5, 1)
    gen = TunnelGenerator.from_difficulty(0.5, 300.0)
    assert world.kind == "tunnel"
    assert world.difficulty == 0.5
    assert world.name == "tunnel-1"
    assert world.shape == (600, 600)
    assert world.resolution == 0.5
    prov = world.provenance
    assert prov["generator"] == "tunnel"
    assert prov["seed"] == 1
    assert prov["difficulty"] == 0.5
    assert prov["params"] == gen.params()
    assert set(prov["params"]) == {f.name for f in dataclasses.fields(TunnelGenerator)} - {"difficulty"}
    json.dumps(prov)  # JSON-serialisable
    # The provenance alone reproduces the world.
    rebuilt = TunnelGenerator(**prov["params"], difficulty=prov["difficulty"]).generate(prov["seed"])
    assert rebuilt.grid.tobytes() == world.grid.tobytes()
    assert gen.generate(1, name="mine").name == "mine"


@pytest.mark.parametrize("size,difficulty,seed", [(100.0, 0.0, 0), (200.0, 0.5, 1), (300.0, 1.0, 2), (40.0, 1.0, 3)])
def test_free_space_is_one_reachable_region(size, difficulty, seed):
    world = _world(size, difficulty, seed)
    free = world.grid == FREE
    _, n = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    assert n == 1
    assert np.array_equal(world.reachable_free, free)
    r, c = world.cell_of(world.start[0], world.start[1])
    assert world.reachable[r, c]
    assert world.start_fits[r, c]
    # The robot can reach nearly all the floor (the rest is within a radius of a wall).
    assert np.count_nonzero(world.reachable) > 0.4 * np.count_nonzero(free)


@pytest.mark.parametrize("size", [100.0, 200.0, 300.0])
@pytest.mark.parametrize("difficulty", [0.0, 0.5, 1.0])
def test_reachable_area_in_documented_range(size, difficulty):
    lo, hi = REACHABLE_FRACTION_RANGE
    assert (lo, hi) == (0.06, 0.14)
    for seed in (0, 1):
        frac = _world(size, difficulty, seed).reachable_area_m2 / size**2
        assert lo <= frac <= hi, (size, difficulty, seed, frac)


@pytest.mark.parametrize("difficulty", [0.0, 0.5, 1.0])
def test_tunnel_widths_between_2_and_6_m(difficulty):
    # Along the medial axis, 2 x clearance is the local tunnel width (plus up to one
    # cell, as clearance runs to the centre of the nearest occupied cell). Caverns,
    # junctions and skeleton spurs are the exceptions, so "most points".
    for seed in (0, 1):
        world = _world(300.0, difficulty, seed)
        skeleton = skeletonize(world.grid == FREE)
        width = 2.0 * world.clearance[skeleton]
        inside = np.mean((width >= 2.0) & (width <= 6.5))
        assert inside >= 0.85, (difficulty, seed, inside)
        assert 2.5 <= float(np.median(width)) <= 6.0


def test_robot_reaches_every_roomy_cell():
    # The wall noise never leaves a tunnel narrower than 1.8 m, so no narrow neck cuts
    # off part of the network: every cell 1 m or more from the nearest occupied cell
    # centre (where the 0.35 m disc fits with room) is reachable from the start.
    for size, difficulty, seed in [(300.0, 1.0, 0), (300.0, 0.5, 1), (100.0, 1.0, 2)]:
        world = _world(size, difficulty, seed)
        roomy = world.clearance >= 1.0
        assert np.count_nonzero(roomy & ~world.reachable) == 0


def test_knobs_follow_difficulty_monotonically():
    gens = [TunnelGenerator.from_difficulty(d, 300.0) for d in np.linspace(0, 1, 6)]
    for a, b in zip(gens, gens[1:]):
        assert b.width_max_m <= a.width_max_m and b.width_min_m <= a.width_min_m
        assert b.node_spacing_m <= a.node_spacing_m
        assert b.branching > a.branching
        assert b.loop_probability > a.loop_probability
        assert b.dead_end_probability > a.dead_end_probability
        assert b.rubble_density >= a.rubble_density
    assert gens[0].width_max_m == 6.0 and gens[-1].width_min_m == 2.0
    assert gens[0].rubble_density == 0.0 and gens[-1].rubble_density > 0


def test_harder_worlds_have_more_junctions_and_boulders():
    easy = [TunnelGenerator.from_difficulty(0.0, 300.0).layout(s) for s in range(3)]
    hard = [TunnelGenerator.from_difficulty(1.0, 300.0).layout(s) for s in range(3)]
    assert np.mean([len(n.junctions) for n in hard]) > 1.3 * np.mean([len(n.junctions) for n in easy])
    assert np.mean([len(n.tunnels) for n in hard]) > np.mean([len(n.tunnels) for n in easy])
    # Every nominal half-width is within the knobs' range (1 to 3 m).
    for net in easy + hard:
        r = np.concatenate([t[:, 2] for t in net.tunnels])
        assert r.min() >= 1.0 - 1e-9 and r.max() <= 3.0 + 1e-9


def test_other_resolutions_and_small_worlds():
    fine = TunnelGenerator.from_difficulty(0.5, 100.0, resolution=0.25).generate(0)
    assert fine.shape == (400, 400)
    coarse = TunnelGenerator.from_difficulty(0.5, 100.0, resolution=1.0).generate(0)
    assert coarse.shape == (100, 100)
    small = TunnelGenerator.from_difficulty(0.0, 40.0).generate(0)
    assert small.shape == (80, 80)
    for world in (fine, coarse, small):
        assert np.array_equal(world.reachable_free, world.grid == FREE)
        frac = world.reachable_area_m2 / world.size_m[0] ** 2
        assert REACHABLE_FRACTION_RANGE[0] <= frac <= REACHABLE_FRACTION_RANGE[1]


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"difficulty": -0.1, "size_m": 100.0}, r"difficulty must be a number in \[0, 1\]"),
        ({"difficulty": 1.5, "size_m": 100.0}, r"difficulty must be a number in \[0, 1\]"),
        ({"difficulty": math.nan, "size_m": 100.0}, r"difficulty must be a number in \[0, 1\]"),
        ({"difficulty": 0.5, "size_m": 39.0}, r"between 40 and 300 m"),
        ({"difficulty": 0.5, "size_m": 301.0}, r"between 40 and 300 m"),
        ({"difficulty": 0.5, "size_m": 100.0, "resolution": 0.0}, r"resolution must be in \(0, 1\]"),
        ({"difficulty": 0.5, "size_m": 100.0, "resolution": -0.5}, r"resolution must be in \(0, 1\]"),
        ({"difficulty": 0.5, "size_m": 100.0, "resolution": 2.0}, r"resolution must be in \(0, 1\]"),
        ({"difficulty": 0.5, "size_m": 300.0, "resolution": 0.05}, r"limit is 4096"),
    ],
)
def test_bad_arguments_raise_one_line_errors(kwargs, match):
    with pytest.raises(AutosearchError, match=match) as info:
        TunnelGenerator.from_difficulty(**kwargs)
    assert "\n" not in str(info.value)


def test_bad_knobs_and_seeds_raise():
    with pytest.raises(AutosearchError, match="width_min_m must be between 2 and 6 m"):
        TunnelGenerator(width_min_m=1.5)
    with pytest.raises(AutosearchError, match="width_max_m must be between"):
        TunnelGenerator(width_min_m=4.0, width_max_m=3.0)
    with pytest.raises(AutosearchError, match=r"branching must be in \[0, 1\]"):
        TunnelGenerator(branching=1.2)
    with pytest.raises(AutosearchError, match="between 40 and 300 m"):
        TunnelGenerator(size_m=20.0)
    gen = TunnelGenerator.from_difficulty(0.0, 100.0)
    for seed in (-1, 1.5, "7", True):
        with pytest.raises(AutosearchError, match="seed must be a non-negative integer"):
            gen.generate(seed)


def test_widen_towards_fades_linearly_from_the_junction():
    # junction_r = 2 m: the widening fades over 2 * 2 + 2 = 6 m. At 0 m the weight is 1
    # (half-width 2), at 3 m 0.5 (1 + (2 - 1) * 0.5 = 1.5), from 6 m on 0 (stays 1).
    # A half-width already wider than the junction's (2.5) is never narrowed.
    r = np.array([1.0, 1.0, 1.0, 1.0, 2.5])
    dist = np.array([0.0, 3.0, 6.0, 9.0, 0.0])
    assert np.allclose(_widen_towards(r, dist, 2.0), [2.0, 1.5, 1.0, 1.0, 2.5])


def test_arc_length_sums_the_segments():
    # Segments of 5 m (a 3-4-5 triangle) and 1 m.
    pts = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]])
    assert np.allclose(_arc_length(pts), [0.0, 5.0, 6.0])


def test_lattice_neighbours_stay_on_the_lattice_in_step_order():
    # 3 x 3 sites, site k = row * 3 + col; steps north (+row), east, south, west.
    lattice = _Lattice(n=3, pos=np.zeros((9, 2)), margin=0.0)
    assert lattice.neighbours(0) == [(0, 3), (1, 1)]  # south-west corner: north and east only
    assert lattice.neighbours(4) == [(0, 7), (1, 5), (2, 1), (3, 3)]  # centre: all four
    assert lattice.neighbours(8) == [(2, 5), (3, 7)]  # north-east corner: south and west
