"""Banks of procedural worlds: many seeds and difficulties of one or both generators.

World i of a bank gets its own seed from ``numpy.random.SeedSequence(seed).spawn``, so a
bank's worlds are independent of one another and of the bank's size up to i; its
difficulty is spread evenly over the requested range (LO for a single world).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.memory import check_fits
from toolkit.worldgen.constants import DEFAULT_RESOLUTION
from toolkit.worldgen.procedural import check_resolution, check_size
from toolkit.worldgen.tunnel import TunnelGenerator
from toolkit.worldgen.urban import UrbanGenerator
from toolkit.worldgen.world import World

#: Most worlds one bank may hold (a bank is built in memory, then written).
MAX_WORLDS = 100_000
#: Memory a generated world holds until the bank is written, per cell: the grid and
#: the derived maps its bank entry computes (clearance float32, reachable masks).
BYTES_PER_CELL = 8

GENERATORS = {"tunnel": TunnelGenerator, "urban": UrbanGenerator}
KINDS = ("tunnel", "urban", "mixed")


def parse_range(text: str, what: str = "difficulty") -> tuple[float, float]:
    """Parse ``LO..HI`` (or one number) into a pair of floats in [0, 1]."""
    parts = text.split("..")
    try:
        lo, hi = (float(parts[0]), float(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or hi is None:
        raise AutosearchError(f"{what} {text!r} is not LO..HI (e.g. 0..1 or 0.2..0.6)")
    if not (0.0 <= lo <= hi <= 1.0):
        raise AutosearchError(f"{what} {text!r}: need 0 <= LO <= HI <= 1")
    return lo, hi


def check_args(kind: str, count: int, seed: int, size_m: float, resolution: float, split: str = "") -> None:
    """Refuse impossible options before any work starts (and before progress bars)."""
    if kind not in KINDS:
        raise AutosearchError(f"unknown world kind {kind!r}: use one of {', '.join(KINDS)}")
    if count < 1:
        raise AutosearchError(f"--count must be at least 1, got {count}")
    if count > MAX_WORLDS:
        raise AutosearchError(f"--count {count:,} is over the limit of {MAX_WORLDS:,} worlds per bank: generate "
                              "several banks (each --seed gives other worlds)")
    if split not in ("", "train", "test"):
        raise AutosearchError(f"split must be 'train', 'test' or '', got {split!r}")
    if seed < 0:
        raise AutosearchError(f"--seed must be non-negative, got {seed}")
    check_size(size_m)
    check_resolution(resolution, size_m)
    cells = (size_m / resolution) ** 2
    check_fits(count * cells * BYTES_PER_CELL, f"{count:,} worlds of {size_m:g} m at {resolution:g} m",
               "ask for fewer worlds (--count), smaller ones (--size) or a coarser --resolution")


def generate_worlds(
    kind: str,
    count: int,
    seed: int,
    difficulty: tuple[float, float] = (0.0, 1.0),
    size_m: float = 300.0,
    resolution: float = DEFAULT_RESOLUTION,
    split: str = "",
    prefix: str | None = None,
    on_world: Callable[[World], None] | None = None,
) -> list[World]:
    """Generate ``count`` worlds of ``kind`` (``tunnel``, ``urban`` or ``mixed``, which
    alternates the two). Names are ``<kind>_<seed>_<i>``, or ``<prefix>_<i>``. ``on_world`` is
    called after each world (progress bars)."""
    check_args(kind, count, seed, size_m, resolution, split)
    lo, hi = difficulty
    levels = np.linspace(lo, hi, count) if count > 1 else np.array([lo])
    children = np.random.SeedSequence(seed).spawn(count)
    worlds = []
    for i, (level, child) in enumerate(zip(levels, children)):
        this_kind = ("tunnel", "urban")[i % 2] if kind == "mixed" else kind
        generator = GENERATORS[this_kind].from_difficulty(float(level), size_m, resolution)
        world_seed = int(child.generate_state(1, dtype=np.uint32)[0])
        name = f"{prefix}_{i:03d}" if prefix else f"{this_kind}_{seed}_{i:03d}"
        world = generator.generate(world_seed, name=name)
        if split:
            world.split = split
        worlds.append(world)
        if on_world is not None:
            on_world(world)
    return worlds
