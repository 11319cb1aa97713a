"""The default worlds shipped in ``data/worlds/``, and how to rebuild them.

- ``subt.h5``: the DARPA SubT courses of ``SUBT_WORLDS``, converted by the tile importer
  from the osrf/subt world files (Apache-2.0; SubT layouts, schematic interiors).
- ``procedural.h5``: tunnel and urban worlds at 100, 200 and 300 m across difficulty
  0..1, a ``train`` split (6 per kind and size, seed 1) and a held-out ``test`` split
  (3 per kind and size, seed 2); each (split, kind, size) group has its own seed.

Rebuilding with the same toolkit gives byte-identical files.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.generate import generate_worlds
from toolkit.worldgen.subt import import_subt
from toolkit.worldgen.world import World

SUBT_WORLDS = (
    [f"urban_circuit_practice_{i:02d}" for i in range(1, 4)]
    + [f"urban_circuit_{i:02d}" for i in range(1, 9)]
    + [f"tunnel_circuit_practice_{i:02d}" for i in range(1, 4)]
)
SUBT_FILE = "subt.h5"
PROCEDURAL_FILE = "procedural.h5"
BANK_FILES = (SUBT_FILE, PROCEDURAL_FILE)
#: (split, seed, worlds per kind and size)
PROCEDURAL_SPLITS = (("train", 1, 6), ("test", 2, 3))
PROCEDURAL_SIZES_M = (100.0, 200.0, 300.0)


def check_subt_dir(subt_dir: str | os.PathLike) -> Path:
    """Refuse a ``subt_dir`` without ``tile_catalog.json`` and the world file of each
    of ``SUBT_WORLDS`` (before any work); return the catalog."""
    subt_dir = Path(subt_dir)
    catalog = subt_dir / "tile_catalog.json"
    if not catalog.is_file():
        raise AutosearchError(f"no SubT tile catalog at {str(catalog)!r}: pass --subt-dir, the folder holding worlds/ and tile_catalog.json")
    missing = [name for name in SUBT_WORLDS if not (subt_dir / "worlds" / f"{name}.sdf").is_file()]
    if missing:
        raise AutosearchError(f"no SubT world {str(subt_dir / 'worlds' / (missing[0] + '.sdf'))!r} (of {len(missing)} "
                              "missing): pass --subt-dir, the folder holding worlds/ and tile_catalog.json")
    return catalog


def subt_worlds(subt_dir: str | os.PathLike, on_world: Callable[[World], None] | None = None) -> list[World]:
    """Import every world of ``SUBT_WORLDS`` from ``subt_dir`` (holding ``worlds/`` and
    ``tile_catalog.json``)."""
    subt_dir = Path(subt_dir)
    catalog = check_subt_dir(subt_dir)
    worlds = []
    for name in SUBT_WORLDS:
        world = import_subt(subt_dir / "worlds" / f"{name}.sdf", catalog)
        worlds.append(world)
        if on_world is not None:
            on_world(world)
    return worlds


def procedural_worlds(on_world: Callable[[World], None] | None = None) -> list[World]:
    """The default procedural bank's worlds, train split first."""
    worlds: list[World] = []
    for split, seed, per in PROCEDURAL_SPLITS:
        for k, kind in enumerate(("tunnel", "urban")):
            for size in PROCEDURAL_SIZES_M:
                # its own seed per (split, kind, size), so no two groups share layouts
                group_seed = int(np.random.SeedSequence([seed, k, int(size)]).generate_state(1, np.uint32)[0])
                prefix = f"{kind}{int(size)}_{split}"
                worlds += generate_worlds(kind, per, group_seed, (0.0, 1.0), size, split=split, prefix=prefix,
                                          on_world=on_world)
    return worlds


def default_world_count() -> int:
    """How many worlds ``build_default_worlds`` makes (for progress bars)."""
    per_split = sum(per for _, _, per in PROCEDURAL_SPLITS)
    return len(SUBT_WORLDS) + 2 * len(PROCEDURAL_SIZES_M) * per_split


def build_default_worlds(
    out_dir: str | os.PathLike,
    subt_dir: str | os.PathLike,
    on_world: Callable[[World], None] | None = None,
) -> dict[str, WorldBank]:
    """Write ``subt.h5`` and ``procedural.h5`` into ``out_dir``; return the banks."""
    out = Path(out_dir)
    if not out.is_dir():
        raise AutosearchError(f"output folder {str(out)!r} does not exist: create it first")
    banks = {
        SUBT_FILE: WorldBank(subt_worlds(subt_dir, on_world)),
        PROCEDURAL_FILE: WorldBank(procedural_worlds(on_world)),
    }
    for file, bank in banks.items():
        bank.save(out / file)
    return banks
