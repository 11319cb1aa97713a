"""Simulator speed benchmark: env-steps/s of ``BatchSim.step`` with random actions.

For every (N, beams, threads): build the sim, warm it up, then time ``repeats`` runs of
``steps`` steps and report the median, with the memory per env on the benchmark worlds.
The worlds are the same layouts at any cell size (``resolution``): 600 x 600 cells at
0.5 m, 3000 x 3000 at 0.1 m, where an env takes 3.4 MB (its three bit planes), so the
default N of 4096 needs 13.9 GB there: pass fewer envs on a smaller machine. Also
memory per env on a 600 x 600-cell world and the JIT compile time, cold (empty numba
cache) and cached, each measured in a fresh interpreter.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence

import numba
import numpy as np

from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World


def bench_worlds(seed: int = 0, resolution: float = 0.5) -> list[World]:
    """Two tunnel and two urban worlds of 300 m x 300 m with ``resolution`` m cells (600 x
    600 cells at 0.5 m); the layouts do not depend on the cell size."""
    from toolkit.worldgen.generate import generate_worlds

    return generate_worlds("mixed", 4, seed, (0.3, 0.7), 300.0, resolution=resolution)


def time_steps(sim: BatchSim, steps: int, repeats: int, seed: int = 0) -> float:
    """Median env-steps/s over ``repeats`` runs of ``steps`` random-action steps."""
    rng = np.random.default_rng(seed)
    n, c = sim.num_envs, sim.config
    actions = [
        np.stack([rng.uniform(c.v_min, c.v_max, n), rng.uniform(-c.w_max, c.w_max, n)], axis=1)
        for _ in range(steps)
    ]
    sim.reset()
    for a in actions[: max(2, steps // 10)]:  # warm-up (JIT, caches, first resets)
        sim.step(a)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for a in actions:
            sim.step(a)
        rates.append(n * steps / (time.perf_counter() - t0))
    return float(np.median(rates))


_COMPILE_SNIPPET = """
import json, time
t0 = time.perf_counter()
import numpy as np
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World
g = np.zeros((20, 20), np.uint8); g[0] = g[-1] = g[:, 0] = g[:, -1] = 1
t1 = time.perf_counter()
sim = BatchSim([World(g, 0.5, (0, 0), (5.0, 5.0, 0.0))], SimConfig(), num_envs=2)
sim.reset(); sim.step(np.zeros((2, 2)))
print(json.dumps({"seconds": time.perf_counter() - t1}))
"""


def compile_times() -> dict[str, float]:
    """JIT compile + first step seconds in a fresh interpreter: cold, then cached."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "cached"):
            p = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], env=env, capture_output=True, text=True, check=True)
            out[label] = json.loads(p.stdout.strip().splitlines()[-1])["seconds"]
    return out


def run_bench(
    num_envs: Sequence[int] = (64, 256, 1024, 4096),
    beams: Sequence[int] = (36, 180),
    threads: Sequence[int] = (1, 2),
    steps: int = 50,
    repeats: int = 5,
    crop_size: int = SimConfig.crop_size,
    with_compile: bool = True,
    on_row: Callable[[dict], None] | None = None,
    resolution: float = 0.5,
) -> dict:
    """Run the benchmark on ``bench_worlds`` at ``resolution`` m per cell; returns {"rows":
    [...], "bytes_per_env_600x600": ..., "compile_s": ...}, each row with the memory per
    env on those worlds."""
    worlds = bench_worlds(resolution=resolution)
    before = numba.get_num_threads()
    rows = []
    try:
        for b in beams:
            config = SimConfig(lidar_beams=b, crop_size=crop_size)
            for n in num_envs:
                for k in threads:
                    if k > numba.config.NUMBA_NUM_THREADS:
                        continue
                    sim = BatchSim(worlds, config, num_envs=n, seed=0, num_threads=k, world_ids=np.arange(n) % len(worlds))
                    row = {"num_envs": n, "beams": b, "threads": k, "crop_size": crop_size,
                           "resolution": resolution, "bytes_per_env": sim.bytes_per_env,
                           "env_steps_per_s": time_steps(sim, steps, repeats)}
                    rows.append(row)
                    if on_row is not None:
                        on_row(row)
                    del sim
    finally:
        numba.set_num_threads(before)
    big = World(np.pad(np.zeros((598, 598), np.uint8), 1, constant_values=1), 0.5, (0, 0), (10.0, 10.0, 0.0))
    result = {
        "rows": rows,
        "bytes_per_env_600x600": BatchSim([big], SimConfig(crop_size=crop_size), num_envs=1).bytes_per_env,
        "worlds": [w.name for w in worlds],
        "steps": steps,
        "repeats": repeats,
        "threading_layer": numba.threading_layer() if rows else None,
    }
    if with_compile:
        result["compile_s"] = compile_times()
    return result
