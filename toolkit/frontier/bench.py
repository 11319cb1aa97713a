"""Planner speed: the time of one planning decision (median over an episode's
decisions, one env, one thread) on 600 x 600-cell worlds, per method."""

from __future__ import annotations

import time

import numba
import numpy as np

from toolkit.frontier.policy import METHODS, FrontierPolicy
from toolkit.sim.batch import BatchSim
from toolkit.errors import AutosearchError
from toolkit.sim.config import SimConfig
from toolkit.sim.rng import POLICY_STREAM, episode_states
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World


def bench_worlds(bank_file, names=None) -> list[World]:
    """The named worlds of ``bank_file``, or by default a 300 m (600 x 600-cell) test
    world of each procedural kind."""
    if names:
        return list(WorldBank.load(bank_file, names=list(names)))
    big = [w for w in WorldBank.load(bank_file, split="test") if w.shape == (600, 600)]
    chosen = [next(w for w in big if w.kind == k) for k in ("tunnel", "urban") if any(w.kind == k for w in big)]
    if not chosen:
        raise AutosearchError(f"no 600 x 600-cell test worlds in {str(bank_file)!r}: pass --world")
    return chosen


def decision_times(world: World, method: str, steps: int = 1000, alpha: float = 0.5, seed: int = 0) -> np.ndarray:
    """Seconds of every policy call that took a planning decision, over one episode."""
    sim = BatchSim([world], SimConfig(crop_size=0), num_envs=1, seed=seed)
    policy = FrontierPolicy(sim, method, (alpha, alpha))
    first = np.arange(1)
    stream = episode_states(seed, first, POLICY_STREAM)
    obs = sim.reset()
    policy.begin_episodes(first, stream)
    policy.act(obs, sim)  # compile
    obs = sim.reset()
    policy.begin_episodes(first, stream)
    times = []
    for _ in range(steps):
        before = policy.decisions[0]
        t0 = time.perf_counter()
        actions = policy.act(obs, sim)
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
