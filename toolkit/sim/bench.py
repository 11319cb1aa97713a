"""Simulator speed benchmark: env-steps/s of ``BatchSim.step`` with random actions.

For every (N, beams, threads): two sims on the same worlds, one without artifacts and
one with ``artifacts`` per world (or the first alone), warmed up, then stepped in turn, step by step, for
``repeats`` x ``steps`` steps; each gets N over its median step time, so that load
from other jobs (a 1 ms step can take 5 when preempted) falls on both alike. Their
ratio, and the median of the paired step-time differences, are the artifact
detector's cost. The worlds are the same layouts at any cell size (``resolution``):
600 x 600 cells at 0.5 m, 3000 x 3000 at 0.1 m, where an env takes 3.4 MB (its three
bit planes), so the default N of 4096 needs 13.9 GB there (twice, for the two sims):
pass fewer envs on a smaller machine. Also memory per env on a 600 x 600-cell world
and the JIT compile time, cold (empty numba cache) and cached, each measured in a
fresh interpreter.
"""

from __future__ import annotations

import dataclasses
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


def with_artifacts(worlds: Sequence[World], count: int, seed: int = 0) -> list[World]:
    """``worlds`` with ``count`` artifacts each (fewer where 10 m spacing leaves no room;
    none for 0), placed as the generators place them."""
    from toolkit.worldgen.artifact_sites import place_artifacts
    from toolkit.worldgen.procedural import ARTIFACT_TYPES_BY_KIND

    rng = np.random.default_rng(seed)
    return [dataclasses.replace(w, artifacts=place_artifacts(w, rng, ARTIFACT_TYPES_BY_KIND.get(w.kind, ("Gas",)),
                                                             count) if count else ()) for w in worlds]


def random_actions(sim: BatchSim, steps: int, seed: int = 0) -> list[np.ndarray]:
    """``steps`` uniform random (v, w) batches for ``sim``."""
    rng = np.random.default_rng(seed)
    n, c = sim.num_envs, sim.config
    return [np.stack([rng.uniform(c.v_min, c.v_max, n), rng.uniform(-c.w_max, c.w_max, n)], axis=1)
            for _ in range(steps)]


def warm_up(sims: Sequence[BatchSim], actions: Sequence[np.ndarray]) -> None:
    """Reset, then a tenth of the steps (JIT, caches, first resets)."""
    for s in sims:
        s.reset()
        for a in actions[: max(2, len(actions) // 10)]:
            s.step(a)


def time_steps(sim: BatchSim | Sequence[BatchSim], steps: int, repeats: int, seed: int = 0):
    """Median env-steps/s over ``repeats`` runs of ``steps`` random-action steps. For a
    list of sims (same N and config) a list: the sims are stepped in turn, step by step,
    and each one's env-steps/s is N over its median step time, so that the moments
    another job takes the core (a step of 1 ms can take 5 when preempted) fall on all
    alike and do not move the comparison."""
    sims = [sim] if isinstance(sim, BatchSim) else list(sim)
    n = sims[0].num_envs
    actions = random_actions(sims[0], steps, seed)
    warm_up(sims, actions)
    if isinstance(sim, BatchSim):
        rates = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for a in actions:
                sim.step(a)
            rates.append(n * steps / (time.perf_counter() - t0))
        return float(np.median(rates))
    return [n / float(np.median(t)) for t in step_times(sims, actions, repeats)]


def step_times(sims: Sequence[BatchSim], actions: Sequence[np.ndarray], repeats: int) -> np.ndarray:
    """float (len(sims), repeats * len(actions)) seconds of every step of every sim,
    the sims stepped in turn (who goes first alternates), after their warm-up."""
    times = np.zeros((len(sims), repeats * len(actions)))
    order = list(range(len(sims)))
    for k in range(repeats):
        for j, a in enumerate(actions):
            for i in order if j % 2 == 0 else order[::-1]:
                t0 = time.perf_counter()
                sims[i].step(a)
                times[i, k * len(actions) + j] = time.perf_counter() - t0
    return times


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
    artifacts: int = 20,
) -> dict:
    """Run the benchmark on ``bench_worlds`` at ``resolution`` m per cell; returns {"rows":
    [...], "bytes_per_env_600x600": ..., "compile_s": ...}, each row with the memory per
    env on those worlds.

    A row's ``env_steps_per_s`` is on the worlds without artifacts, ``env_steps_per_s_artifacts``
    with ``artifacts`` per world (each N over the median step time), ``artifact_ratio``
    the second over the first; ``artifact_us_per_step`` is the median of the paired
    step-time differences (the same actions and trajectories: artifacts change no
    motion), ``artifact_cost_fraction`` that over the median step without artifacts.
    With ``artifacts`` 0 the sim without artifacts is timed alone (the four artifact
    figures None): at fine cells a second sim stepped in turn evicts the first one's
    planes from the cache, which a training run, with one sim, does not see."""
    worlds = with_artifacts(bench_worlds(resolution=resolution), 0)
    armed = with_artifacts(worlds, artifacts) if artifacts else None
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
                            for ws in ((worlds, armed) if armed else (worlds,))]
                    actions = random_actions(sims[0], steps)
                    warm_up(sims, actions)
                    t = step_times(sims, actions, repeats)
                    rates = n / np.median(t, axis=1)
                    row = {"num_envs": n, "beams": b, "threads": k, "crop_size": crop_size,
                           "resolution": resolution, "bytes_per_env": sims[0].bytes_per_env,
                           "env_steps_per_s": float(rates[0]), "env_steps_per_s_artifacts": None,
                           "artifact_ratio": None, "artifact_us_per_step": None, "artifact_cost_fraction": None}
                    if armed:
                        # the robust figure: the median of the paired per-step differences
                        cost = float(np.median(t[1] - t[0]))
                        row.update(env_steps_per_s_artifacts=float(rates[1]), artifact_ratio=float(rates[1] / rates[0]),
                                   artifact_us_per_step=cost * 1e6, artifact_cost_fraction=cost / float(np.median(t[0])))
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
        "artifacts_per_world": [len(w.artifacts) for w in armed] if armed else [0] * len(worlds),
        "steps": steps,
        "repeats": repeats,
        "threading_layer": numba.threading_layer() if rows else None,
    }
    if with_compile:
        result["compile_s"] = compile_times()
    return result
