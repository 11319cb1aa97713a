"""Dataset speed benchmark: collection, writing, size on disk, shuffled reads.

1. Collect ``episodes`` episodes of ``method`` with ``envs`` envs into a dataset folder
   (a temporary one unless ``out``): transitions/s of the whole collection (simulator,
   planner, recording, writing) and of the writing alone (part files, links, metadata,
   final consolidation), and bytes per transition on disk.
2. Read it back as shuffled mini-batches: the numpy batches (``iter_batches``) and the
   PyTorch ``TransitionDataset`` (float observations, as behaviour cloning uses them).
   ``read_bench`` times the reads alone, on any dataset.

Thread counts are the caller's (numba's and torch's); report them with the figures.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from toolkit.dataset.collect import collect
from toolkit.dataset.config import CollectConfig
from toolkit.dataset.reader import RolloutReader
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank


def _read_rate(fn: Callable[[], Any], passes: int) -> tuple[float, int]:
    """(transitions/s, transitions) of ``passes`` calls of ``fn`` (each returns a count)."""
    t0 = time.perf_counter()
    n = sum(fn() for _ in range(passes))
    return n / (time.perf_counter() - t0), n


def read_bench(path: str | Path, batch_size: int = 256, passes: int = 2,
               buffer_transitions: int = 65536) -> dict[str, Any]:
    """Transitions/s of shuffled mini-batches (observations and actions, as behaviour
    cloning reads them) from the dataset at ``path``: numpy codes, numpy float32 and the
    PyTorch ``TransitionDataset``, each the mean over ``passes`` passes."""
    from toolkit.dataset.reader import TransitionDataset

    fields = ("observations", "actions")
    with RolloutReader(path) as reader:
        transitions = reader.transitions()

        def numpy_pass(decode: bool) -> int:
            return sum(len(b["actions"]) for b in reader.iter_batches(
                batch_size, fields=fields, decode=decode, buffer_transitions=buffer_transitions))

        # untimed warm-up over a few episodes (file pages, buffers, the prefetch thread)
        sum(1 for _ in reader.iter_batches(batch_size, fields=fields, episodes=range(min(len(reader), 48)),
                                           buffer_transitions=buffer_transitions))
        raw_rate, _ = _read_rate(lambda: numpy_pass(False), passes)
        dec_rate, _ = _read_rate(lambda: numpy_pass(True), passes)
    ds = TransitionDataset(path, batch_size=batch_size, fields=fields, buffer_transitions=buffer_transitions)
    torch_rate, n_read = _read_rate(lambda: sum(int(b["actions"].shape[0]) for b in ds), passes)
    return {"read_dataset_transitions": transitions, "batch_size": batch_size, "buffer_transitions": buffer_transitions,
            "read_passes": passes, "read_transitions": n_read, "read_numpy_codes_per_s": raw_rate,
            "read_numpy_float_per_s": dec_rate, "read_torch_per_s": torch_rate}


def run_bench(worlds: str = "data/worlds/subt.h5", world_names: tuple[str, ...] = ("urban_circuit_practice_03",),
              method: str = "camera-frontier", alpha_range=(0.25, 0.75), episodes: int = 32, envs: int = 16,
              max_steps: int = 1000, batch_size: int = 256, passes: int = 2, buffer_transitions: int = 16384,
              seed: int = 0, out: str | Path | None = None,
              on_episode: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Collect a dataset and time it (see the module docstring); ``out`` keeps it. The
    read buffer defaults to 16k transitions so that a small benchmark dataset spans
    several buffers (prefetching engages as it does on large datasets)."""
    import numba
    import torch

    bank = WorldBank.load(worlds, names=list(world_names) or None)
    cfg = CollectConfig(method=method, alpha_range=tuple(alpha_range), worlds=str(worlds),
                        world_names=tuple(world_names), episodes=episodes, envs=envs, seed=seed,
                        sim=SimConfig(max_steps=max_steps), description="autosearch bench dataset")
    tmp = None
    if out is None:
        tmp = Path(tempfile.mkdtemp(prefix="autosearch-bench-"))
        out = tmp / "bench-v0"
    try:
        # A short warm-up run compiles the kernels, so the timed run measures steady state.
        warm = Path(tempfile.mkdtemp(prefix="autosearch-warm-"))
        try:
            collect(CollectConfig(method=method, alpha_range=tuple(alpha_range), worlds=str(worlds),
                                  world_names=tuple(world_names), episodes=1, envs=1, seed=seed,
                                  sim=SimConfig(max_steps=5)), bank, warm / "w-v0", argv=[])
        finally:
            shutil.rmtree(warm, ignore_errors=True)
        res = collect(cfg, bank, out, force=True, on_episode=on_episode, argv=["autosearch", "bench", "dataset"])
        reads = read_bench(out, batch_size, passes, buffer_transitions)
        write_s = res.write_seconds + res.finish_seconds
        return {
            "method": method, "worlds": list(world_names), "episodes": res.episodes, "envs": envs,
            "max_steps": max_steps, "transitions": res.steps, "numba_threads": numba.get_num_threads(),
            "torch_threads": torch.get_num_threads(),
            "collect_s": res.seconds, "collect_per_s": res.steps / res.seconds,
            "write_s": write_s, "write_per_s": res.steps / write_s if write_s else float("inf"),
            "consolidate_s": res.finish_seconds,
            "bytes": res.bytes, "bytes_per_transition": res.bytes / res.steps,
            "minutes_per_million": 1e6 / (res.steps / res.seconds) / 60,
            **reads,
            "path": str(out) if tmp is None else None,
        }
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
