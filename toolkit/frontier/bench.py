"""Planner speed: the time of one planning decision (median over an episode's
decisions, one env, one thread) on 600 x 600-cell worlds, per method."""

from __future__ import annotations

import time

import numba
import numpy as np

from toolkit.frontier.policy import METHODS, FrontierPolicy
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World


def decision_times(world: World, method: str, steps: int = 1000, alpha: float = 0.5, seed: int = 0) -> np.ndarray:
    """Seconds of every policy call that took a planning decision, over one episode."""
    sim = BatchSim([world], SimConfig(crop_size=0), num_envs=1, seed=seed)
    policy = FrontierPolicy(sim, method, (alpha, alpha), seed=seed)
    obs = sim.reset()
    policy(obs, sim)  # compile
    obs = sim.reset()
    times = []
    for _ in range(steps):
        before = policy.decisions[0]
        t0 = time.perf_counter()
        actions = policy(obs, sim)
        dt = time.perf_counter() - t0
        if policy.decisions[0] != before:
            times.append(dt)
        obs, _, _, _, info = sim.step(actions)
        if info["done"][0]:
            break
    return np.array(times)


def run_bench(worlds: list[World], methods=tuple(METHODS), steps: int = 1000) -> list[dict]:
    """Median and 90th percentile decision time per (world, method), one numba thread."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    rows = []
    try:
        for world in worlds:
            for method in methods:
                t = decision_times(world, method, steps)
                rows.append({"world": world.name, "cells": int(world.grid.size), "method": method,
                             "decisions": len(t), "median_ms": 1000 * float(np.median(t)),
                             "p90_ms": 1000 * float(np.percentile(t, 90))})
    finally:
        numba.set_num_threads(before)
    return rows
