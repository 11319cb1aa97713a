"""Write the fine-resolution worlds that ``autosearch bench frontier`` is timed on.

- ``urban_140x54_0.1``: a 140 m x 54 m crop (the lowest 540 rows) of the procedural
  urban world ``UrbanGenerator.from_difficulty(0.5, 140 m, 0.1 m)`` of seed 8, its
  pockets that the robot cannot reach from the generator's start filled in: a floor
  plan of rooms, corridors and doors at 0.1 m (1400 x 540 cells).
- ``warehouse``: ``../shared/maps/nav2_warehouse`` at its native 0.03 m
  (1006 x 1674 cells), and ``warehouse_0.05``: the same resampled to 0.05 m.

Deterministic: the same command writes the same bank.

    python tools/bench_maps.py --out runs/fine.h5
    python cli.py bench frontier --worlds runs/fine.h5
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's toolkit first

from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.rosmap import import_ros_map
from toolkit.worldgen.urban import UrbanGenerator
from toolkit.worldgen.world import World, keep_reachable

MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"


def urban_crop(seed: int = 8, width_m: float = 140.0, height_m: float = 54.0, res: float = 0.1) -> World:
    """The lowest ``height_m`` of a ``width_m`` urban square at ``res``."""
    full = UrbanGenerator.from_difficulty(0.5, width_m, res).generate(seed, name="urban_full")
    rows = int(round(height_m / res))
    crop = World(full.grid[:rows].copy(), res, full.origin, full.start, name=f"urban_{width_m:.0f}x{height_m:.0f}_{res}",
                 kind="urban", provenance={"generator": "urban", "seed": seed, "difficulty": 0.5, "size_m": width_m,
                                           "resolution": res, "crop_rows": rows, "tool": "tools/bench_maps.py"})
    return keep_reachable(crop)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--maps", type=Path, default=MAPS)
    args = ap.parse_args()
    yaml = args.maps / "nav2_warehouse" / "warehouse.yaml"
    worlds = [urban_crop(), import_ros_map(yaml, None, name="warehouse"),
              import_ros_map(yaml, 0.05, name="warehouse_0.05")]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    WorldBank(worlds).save(args.out)
    for w in worlds:
        print(f"{w.name}: {w.shape[1]} x {w.shape[0]} cells at {w.resolution} m, reachable {w.reachable_area_m2:,.0f} m²")


if __name__ == "__main__":
    main()
