"""Evaluate every method on the real maps of ``../shared/maps`` (at their own resolution
and at 0.5 m) and on three SubT courses, and print one table row per world and method.

Per (world, method): 16 episodes (``--episodes``) of 1000 steps from random starts
(the same starts for every method), alpha 0.5 for the planners. Columns: mean searched
m² after 500 s (an episode that ends early keeps its area), mean search speed (the
paper's A / T), mean coverage (searched over reachable), collisions, exhausted
episodes and their mean coverage. Results go to a JSON-lines file as they finish, so
an interrupted run resumes where it stopped; nothing is written into the repository.

    python tools/real_maps.py --results runs/real_maps.jsonl --threads 1
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's toolkit first

from toolkit.errors import AutosearchError
from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.runner import run_eval
from toolkit.sim.config import SimConfig
from toolkit.sim.searchable import searchable_area_m2
from toolkit.threads import set_threads
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.importers import import_world

REPO = Path(__file__).resolve().parents[1]
MAPS = REPO.parent / "shared" / "maps"
SUBT = ("urban_circuit_practice_03", "urban_circuit_01", "tunnel_circuit_practice_01")
METHODS = ("camera-frontier", "map-frontier", "oracle-camera-frontier", "oracle-map-frontier", "random")


def worlds(maps_dir: Path, subt_bank: Path, only: set[str] | None):
    """(label, World or None, note) for every map at native and 0.5 m, then SubT."""
    for yaml in sorted(maps_dir.glob("*/*.yaml")):
        for res, tag in ((None, "native"), (0.5, "0.5 m")):
            label = f"{yaml.parent.name}/{yaml.stem} {tag}"
            if only and label not in only and yaml.stem not in only:
                continue
            try:
                yield label, import_world(yaml, res), ""
            except AutosearchError as exc:
                yield label, None, str(exc)
    for w in WorldBank.load(subt_bank, names=list(SUBT)):
        label = f"subt/{w.name} 0.5 m"
        if not only or label in only or w.name in only:
            yield label, w, ""


def coverage_area(world) -> float:
    """The coverage denominator the simulator uses, m² (``toolkit.sim.searchable``)."""
    sim = SimConfig()
    return searchable_area_m2(world, sim.robot_radius, sim.camera_range)


def evaluate(world, method: str, episodes: int, seed: int, envs: int) -> dict:
    cfg = EvalConfig(method=method, alpha_range=(0.5, 0.5), worlds="(in memory)", episodes=episodes, envs=envs,
                     seed=seed, sim=SimConfig(random_start=True, crop_size=0))
    t0 = time.perf_counter()
    result = run_eval(cfg, WorldBank([world]))
    rows = result.rows
    ex = [r for r in rows if r["exhausted"]]
    return {
        "searched_m2": float(np.mean([r["searched_m2"] for r in rows])),
        "speed": float(np.mean([r["search_speed"] for r in rows])),
        "coverage": float(np.mean([r["coverage"] for r in rows])),
        "collisions": int(sum(r["collisions"] for r in rows)),
        "exhausted": len(ex),
        "exhausted_coverage": float(np.mean([r["coverage"] for r in ex])) if ex else None,
        "decisions": float(np.mean([r["decisions"] for r in rows])),
        "seconds": time.perf_counter() - t0,
    }


def table(results: list[dict]) -> str:
    lines = ["| world | cells | reachable m² | method | searched m² (500 s) | speed m²/s | coverage | collisions "
             "| exhausted (their coverage) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.get("note"):
            lines.append(f"| {r['world']} | – | – | – | {r['note']} | | | | |")
            continue
        ex = f"{r['exhausted']}" + (f" ({r['exhausted_coverage']:.2f})" if r["exhausted"] else "")
        lines.append(f"| {r['world']} | {r['cells']:,} | {r['reachable_m2']:,.0f} | {r['method']} | "
                     f"{r['searched_m2']:,.1f} | {r['speed']:.2f} | {r['coverage']:.3f} | {r['collisions']} | {ex} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", type=Path, required=True, help="JSON-lines file (appended; resumes)")
    ap.add_argument("--maps", type=Path, default=MAPS)
    ap.add_argument("--subt", type=Path, default=REPO / "data" / "worlds" / "subt.h5")
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--worlds", default="", help="comma-separated labels or names (default: all)")
    args = ap.parse_args()
    set_threads(args.threads)
    done = {}
    args.results.parent.mkdir(parents=True, exist_ok=True)
    if args.results.exists():
        for line in args.results.read_text().splitlines():
            r = json.loads(line)
            done[(r["world"], r.get("method"))] = r
    only = {w for w in args.worlds.split(",") if w} or None
    results = []
    for label, world, note in worlds(args.maps, args.subt, only):
        if world is None:
            results.append({"world": label, "note": note})
            continue
        for method in args.methods.split(","):
            key = (label, method)
            if key not in done:
                r = {"world": label, "method": method, "cells": int(world.grid.size),
                     "resolution": world.resolution, "reachable_m2": coverage_area(world),
                     **evaluate(world, method, args.episodes, args.seed, args.envs)}
                with args.results.open("a") as fh:
                    fh.write(json.dumps(r) + "\n")
                done[key] = r
                print(f"{label} {method}: {r['searched_m2']:.1f} m², {r['speed']:.2f} m²/s, "
                      f"{r['collisions']} collisions, {r['exhausted']} exhausted ({r['seconds']:.0f} s)",
                      file=sys.stderr, flush=True)
            results.append(done[key])
    print(table(results))


if __name__ == "__main__":
    main()
