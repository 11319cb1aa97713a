"""Hand-made run folders in the toolkit's run format (no simulation): evaluations with
curves and training runs, with values chosen so that every metric can be computed by
hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from toolkit.evaluate.runner import COLUMNS
from toolkit.evaluate.rundir import write_curves
from toolkit.provenance import file_sha256
from toolkit.rundir import CURVES, EPISODES, write_episodes, write_manifest
from toolkit.sim.config import SimConfig

#: max_steps 100 x dt 0.5 s: T_budget = 50 s; camera 5 m, v_max 0.6 m/s.
SIM = SimConfig(max_steps=100, dt=0.5).to_dict()
TRAIN_COLUMNS = ("episode", "iteration", "env_steps", "wall_s", "world", "level", "search_speed", "search_rate",
                 "searched_m2", "coverage", "collision", "steps")


def eval_run(folder: Path, method: str, episodes: list[dict], sim: dict | None = None, seed: int = 0,
             artifacts: bool = True, config: dict | None = None, bank: Path | None = None) -> Path:
    """An evaluation run: ``episodes`` give world, searched_m2, steps (time_s = steps
    dt) and optionally alpha, collisions, coverage, start, ``found_at`` (the steps at
    which artifacts were found) and ``total`` (the world's artifacts); curves rise
    linearly to the final area, count the artifacts found by each step, and are NaN
    after the episode's end. ``artifacts=False`` writes a run as the toolkit did before
    artifacts (no artifact columns or curves). ``config`` adds to the manifest's config
    (e.g. ``alpha_range``); ``bank`` is the world bank it records (its worlds' kinds)."""
    sim = {**SIM, **(sim or {})}
    folder.mkdir(parents=True)
    rows, curves = [], np.full((len(episodes), sim["max_steps"] + 1), np.nan, np.float32)
    found = curves.copy()
    for j, e in enumerate(episodes):
        steps = e.get("steps", sim["max_steps"])
        t = steps * sim["dt"]
        rows.append({"method": method, "alpha": e.get("alpha", 0.5), "world": e.get("world", "w"), "seed": seed,
                     "episode": e.get("episode", j), "steps": steps, "searched_m2": e["area"], "time_s": t,
                     "search_speed": e["area"] / t, "coverage": e.get("coverage", e["area"] / 1000.0),
                     "path_m": 0.0, "collisions": e.get("collisions", 0), "decisions": 1, "exhausted": False,
                     "start_x": e.get("start", (1.0, 2.0, 0.0))[0], "start_y": e.get("start", (1.0, 2.0, 0.0))[1],
                     "start_yaw": e.get("start", (1.0, 2.0, 0.0))[2],
                     "artifacts_found": len(e.get("found_at", ())), "artifacts_total": e.get("total", 0),
                     "end_reason": "collision" if e.get("collisions", 0) else "time", "agreement": float("nan")})
        curves[j, : steps + 1] = np.linspace(0.0, e["area"], steps + 1)
        found[j, : steps + 1] = [sum(k <= t for k in e.get("found_at", ())) for t in range(steps + 1)]
    if not artifacts:
        columns = tuple(c for c in COLUMNS if not c.startswith("artifacts_") and c not in ("end_reason", "agreement"))
        rows = [{c: r[c] for c in columns} for r in rows]
        write_episodes(folder / EPISODES, columns, rows)
        write_curves(folder / CURVES, sim["dt"], {"searched_m2": curves})
    else:
        write_episodes(folder / EPISODES, COLUMNS, rows)
        write_curves(folder / CURVES, sim["dt"], {"searched_m2": curves, "artifacts_found": found})
    write_manifest(folder, {"kind": "eval", "seed": seed, "git_commit": "abc123",
                            **({"world_bank_sha256": file_sha256(bank)} if bank else {}),
                            "config": {"method": method, "seed": seed, "sim": sim,
                                       "worlds": str(bank) if bank else "no/such/bank.h5", **(config or {})}})
    return folder


def train_run(folder: Path, episodes: list[dict], sim: dict | None = None) -> Path:
    """A training run in the fixed format of 'autosearch train': one row per finished
    episode (``episodes`` give world, area, steps, collision)."""
    sim = {**SIM, **(sim or {})}
    folder.mkdir(parents=True)
    rows = []
    budget = sim["max_steps"] * sim["dt"]
    for j, e in enumerate(episodes):
        steps = e.get("steps", sim["max_steps"])
        rows.append({"episode": j, "iteration": j // 4, "env_steps": 100 * (j + 1), "wall_s": 0.1 * j,
                     "world": e.get("world", "w"), "level": 0, "search_speed": e["area"] / (steps * sim["dt"]),
                     "search_rate": e["area"] / budget, "searched_m2": e["area"], "coverage": e["area"] / 1000.0,
                     "collision": e.get("collision", False), "steps": steps})
    write_episodes(folder / EPISODES, TRAIN_COLUMNS, rows)
    write_manifest(folder, {"kind": "train", "git_commit": "def456", "config": {"seed": 0, "sim": sim}})
    return folder


def three_episodes() -> list[dict]:
    """The metrics tests' episodes (T_budget 50 s): 100 m² in 50 s; 20 m² and a
    collision after 1 s (2 steps); 75 m² in 50 s."""
    return [{"area": 100.0, "alpha": 0.3}, {"area": 20.0, "steps": 2, "collisions": 1, "alpha": 0.6},
            {"area": 75.0, "alpha": 0.9}]


def bank_of(path: Path, kinds: dict[str, str]) -> Path:
    """A world bank of tiny worlds named and of the kinds ``kinds`` (name -> kind)."""
    from toolkit.worldgen.bank import WorldBank
    from toolkit.worldgen.world import World

    grid = np.ones((8, 8), np.uint8)
    grid[1:-1, 1:-1] = 0
    WorldBank([World(grid, 0.5, (0.0, 0.0), (1.0, 1.0, 0.0), name=n, kind=k) for n, k in kinds.items()]).save(path)
    return path
