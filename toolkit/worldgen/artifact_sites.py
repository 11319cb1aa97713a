"""Where procedural worlds hide their artifacts: a seeded number, in reachable cells,
in rooms and dead ends more than in corridors.

- **Count**: about one artifact per ``AREA_PER_ARTIFACT_M2`` of reachable free area (the
  median area per artifact of the shipped SubT courses, which hide 20 each), times a factor
  drawn uniformly from ``COUNT_SPREAD``, rounded, at least 1 and at most ``MAX_ARTIFACTS``.
- **Types**: the world kind's SubT circuit types (``TUNNEL_TYPES``, ``URBAN_TYPES``) in
  turn, then shuffled, so that every type appears about equally often, as in SubT.
- **Sites**: cells the robot's centre can reach (``World.reachable``). From each cell
  ``SIGHT_RAYS`` lines of sight of ``SIGHT_M`` are cast; the rays that reach their full
  length form runs around the circle. A *corridor* cell has exactly two runs (both ways
  along the passage). Every other cell is a *room or dead end*: one run or none (the end
  of a dead-end tunnel, a room entered by one door, the middle of a hall wider than the
  rays) or three and more (rooms with several doors or furniture, halls, junctions and
  the caverns at them). Room and dead-end cells weigh ``ROOM_WEIGHT`` times as much as
  corridor cells, so artifacts sit in rooms and dead ends more than in corridors, yet
  anywhere (the corridor shares of the default procedural bank:
  docs/results/2026-12-15-artifact-placement.md).
- **Spacing**: sites are drawn one at a time; cells within ``MIN_SPACING_M`` of a drawn
  artifact are left out of the later draws (fewer artifacts when nothing is left).
- **Randomness**: a stream of its own, ``artifact_rng(seed, attempt)``
  (``SeedSequence(seed, spawn_key=(ARTIFACT_STREAM, attempt))``), apart from the layout
  streams ``(attempt,)``: adding artifacts changes no layout draw, so the grids of a seed
  stay byte-identical.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from toolkit.worldgen.artifacts import Artifact
from toolkit.worldgen.constants import FREE
from toolkit.worldgen.world import World

#: Reachable free area per artifact, m² (the shipped SubT courses: 918-1814, median 1206).
AREA_PER_ARTIFACT_M2 = 1200.0
#: The count's random factor, uniform in this range.
COUNT_SPREAD = (0.75, 1.25)
#: Most artifacts a procedural world gets.
MAX_ARTIFACTS = 40
#: Least distance between two artifacts, metres (SubT courses: mostly 8 m or more).
MIN_SPACING_M = 10.0
#: Lines of sight cast from a cell to classify it, and their length (metres): longer
#: than the widest procedural corridor (6 m), so a corridor's far wall blocks the rays
#: across it; 5.6 degrees apart, so a 1.5 m door or corridor passes at least one ray.
SIGHT_RAYS = 64
SIGHT_M = 6.0
#: Weight of a room or dead-end cell against a corridor cell.
ROOM_WEIGHT = 4.0
#: First spawn-key entry of the artifact stream; layout streams are ``(attempt,)``.
ARTIFACT_STREAM = 0xA27


def artifact_rng(seed: int, attempt: int) -> np.random.Generator:
    """The artifact stream of layout attempt ``attempt`` of world ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(ARTIFACT_STREAM, attempt)))


def sight_openings(grid: np.ndarray, resolution: float, rays: int = SIGHT_RAYS, length_m: float = SIGHT_M) -> np.ndarray:
    """int (H, W): per cell, the runs of consecutive rays (around the circle) that reach
    ``length_m`` from the cell centre through free cells only; 0 where none does or all do.

    A ray is tested at every half cell along it; outside the grid counts as occupied.
    """
    k = int(math.ceil(length_m / resolution)) + 1
    occupied = np.pad(grid != FREE, k, constant_values=True)
    h, w = grid.shape
    steps = np.arange(0.5, length_m / resolution + 1e-9, 0.5)
    reach = np.empty((rays, h, w), bool)
    for j in range(rays):
        theta = 2 * math.pi * j / rays
        # distinct cell offsets along the ray, from the cell centre
        offs = dict.fromkeys(zip(np.floor(0.5 + steps * math.sin(theta)).astype(int).tolist(),
                                 np.floor(0.5 + steps * math.cos(theta)).astype(int).tolist()))
        blocked = np.zeros((h, w), bool)
        for dr, dc in offs:
            blocked |= occupied[k + dr : k + dr + h, k + dc : k + dc + w]
        reach[j] = ~blocked
    starts = reach & ~np.roll(reach, 1, axis=0)  # a run begins where ray j reaches and ray j - 1 does not
    return starts.sum(axis=0)


def corridor_cells(world: World) -> np.ndarray:
    """Bool (H, W): free cells whose lines of sight leave in exactly two runs."""
    return (sight_openings(world.grid, world.resolution) == 2) & (world.grid == FREE)


def artifact_count(world: World, rng: np.random.Generator) -> int:
    """The seeded number of artifacts for ``world`` (see the module docstring)."""
    factor = rng.uniform(*COUNT_SPREAD)
    return int(min(MAX_ARTIFACTS, max(1, round(world.reachable_area_m2 / AREA_PER_ARTIFACT_M2 * factor))))


def place_artifacts(world: World, rng: np.random.Generator, types: Sequence[str],
                    count: int | None = None) -> tuple[Artifact, ...]:
    """Artifacts of ``types`` for ``world``, drawn from ``rng``: ``count`` of them (default
    ``artifact_count``), or fewer if the spacing leaves no site."""
    n = artifact_count(world, rng) if count is None else int(count)
    sites = world.reachable
    rows, cols = np.nonzero(sites)
    if n <= 0 or rows.size == 0:
        return ()
    weight = np.where(corridor_cells(world)[rows, cols], 1.0, ROOM_WEIGHT)
    order = [types[k % len(types)] for k in range(n)]
    rng.shuffle(order)
    spacing = (MIN_SPACING_M / world.resolution) ** 2
    out = []
    for t in order:
        total = weight.sum()
        if total <= 0:
            break
        k = int(np.searchsorted(np.cumsum(weight), rng.uniform(0.0, total), side="right"))
        k = min(k, weight.size - 1)
        r, c = int(rows[k]), int(cols[k])
        x, y = world.centre_of(r, c)
        out.append(Artifact(t, x, y))
        weight[(rows - r) ** 2 + (cols - c) ** 2 < spacing] = 0.0
    return tuple(out)
