"""Simulator speed benchmark: env-steps/s of ``BatchSim.step`` with random actions.

For every (N, beams, threads): build the sim, warm it up, then time ``repeats`` runs of
``steps`` steps and report the median. Each setting is timed twice, on the same worlds
without artifacts and with ``artifacts`` per world, the runs of the two interleaved so
that load from other jobs falls on both alike; the ratio is the artifact detector's
cost. Also memory per env on a 600 x 600-cell world and the JIT compile time, cold
(empty numba cache) and cached, each measured in a fresh interpreter.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import dataclasses
import time
from collections.abc import Callable, Sequence

import numba
import numpy as np

from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World


def bench_worlds(seed: int = 0) -> list[World]:
    """Two tunnel and two urban worlds of 300 m x 300 m at 0.5 m (600 x 600 cells)."""
    from toolkit.worldgen.generate import generate_worlds

    return generate_worlds("mixed", 4, seed, (0.3, 0.7), 300.0)


def with_artifacts(worlds: Sequence[World], count: int, seed: int = 0) -> list[World]:
    """``worlds`` with ``count`` artifacts each (fewer where 10 m spacing leaves no room;
    none for 0), placed as the generators place them."""
    from toolkit.worldgen.artifact_sites import place_artifacts
    from toolkit.worldgen.procedural import ARTIFACT_TYPES_BY_KIND

    rng = np.random.default_rng(seed)
    return [dataclasses.replace(w, artifacts=place_artifacts(w, rng, ARTIFACT_TYPES_BY_KIND.get(w.kind, ("Gas",)),
                                                             count) if count else ()) for w in worlds]


def time_steps(sim: BatchSim | Sequence[BatchSim], steps: int, repeats: int, seed: int = 0):
    """Median env-steps/s over ``repeats`` runs of ``steps`` random-action steps; for a
    list of sims (same N and config) a list of medians, their runs interleaved."""
    sims = [sim] if isinstance(sim, BatchSim) else list(sim)
    rng = np.random.default_rng(seed)
    n, c = sims[0].num_envs, sims[0].config
    actions = [
        np.stack([rng.uniform(c.v_min, c.v_max, n), rng.uniform(-c.w_max, c.w_max, n)], axis=1)
        for _ in range(steps)
    ]
    for s in sims:
        s.reset()
        for a in actions[: max(2, steps // 10)]:  # warm-up (JIT, caches, first resets)
            s.step(a)
    rates: list[list[float]] = [[] for _ in sims]
    for _ in range(repeats):
        for s, r in zip(sims, rates):
            t0 = time.perf_counter()
            for a in actions:
                s.step(a)
            r.append(n * steps / (time.perf_counter() - t0))
    medians = [float(np.median(r)) for r in rates]
    return medians[0] if isinstance(sim, BatchSim) else medians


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
    artifacts: int = 20,
) -> dict:
    """Run the benchmark; returns {"rows": [...], "bytes_per_env": ..., "compile_s": ...}.

    A row's ``env_steps_per_s`` is on the worlds without artifacts, ``env_steps_per_s_artifacts``
    with ``artifacts`` per world, ``artifact_ratio`` the second over the first."""
    worlds = with_artifacts(bench_worlds(), 0)
    armed = with_artifacts(worlds, artifacts)
    before = numba.get_num_threads()
    rows = []
    try:
        for b in beams:
            config = SimConfig(lidar_beams=b, crop_size=crop_size)
            for n in num_envs:
                for k in threads:
                    if k > numba.config.NUMBA_NUM_THREADS:
                        continue
                    sims = [BatchSim(ws, config, num_envs=n, seed=0, num_threads=k, world_ids=np.arange(n) % len(ws))
                            for ws in (worlds, armed)]
                    plain, with_art = time_steps(sims, steps, repeats)
                    row = {"num_envs": n, "beams": b, "threads": k, "crop_size": crop_size,
                           "env_steps_per_s": plain, "env_steps_per_s_artifacts": with_art,
                           "artifact_ratio": with_art / plain}
                    rows.append(row)
                    if on_row is not None:
                        on_row(row)
                    del sims
    finally:
        numba.set_num_threads(before)
    big = World(np.pad(np.zeros((598, 598), np.uint8), 1, constant_values=1), 0.5, (0, 0), (10.0, 10.0, 0.0))
    result = {
        "rows": rows,
        "bytes_per_env_600x600": BatchSim([big], SimConfig(crop_size=crop_size), num_envs=1).bytes_per_env,
        "worlds": [w.name for w in worlds],
        "artifacts_per_world": [len(w.artifacts) for w in armed],
        "steps": steps,
        "repeats": repeats,
        "threading_layer": numba.threading_layer() if rows else None,
    }
    if with_compile:
        result["compile_s"] = compile_times()
    return result
