"""Run a policy for a number of episodes per world and gather per-episode figures and
searched-area-vs-time curves."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from toolkit.evaluate.config import EvalConfig
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.policies import make_policy
from toolkit.worldgen.bank import WorldBank

#: Columns of episodes.csv, in order.
COLUMNS = ("method", "alpha", "world", "seed", "episode", "searched_m2", "time_s", "search_speed", "coverage",
           "path_m", "collisions", "decisions", "exhausted")


@dataclasses.dataclass
class EvalResult:
    """Per-episode rows (dicts keyed by ``COLUMNS``) and curves: float32 (E, T + 1)
    searched m² after reset and after each step, NaN after the episode ended."""

    rows: list[dict]
    curves: np.ndarray
    env_steps: int
    seconds: float


def run_eval(config: EvalConfig, bank: WorldBank, on_episode: Callable[[dict], None] | None = None) -> EvalResult:
    """Run ``config.episodes`` episodes of ``config.method`` on every world of ``bank``."""
    import time

    rows, curves = [], []
    steps_done = 0
    t0 = time.perf_counter()
    for w_index, world in enumerate(bank):
        n = min(config.envs, config.episodes)
        # A seed per world, so adding a world does not change the others' episodes.
        seed = config.seed + 1000 * w_index
        sim = BatchSim([world], config.sim, num_envs=n, seed=seed)
        policy = make_policy(config.method, sim, config.alpha_range, seed, config.frontier)
        obs = sim.reset()
        area = np.full((n, config.sim.max_steps + 1), np.nan, np.float32)
        cell_m2 = world.resolution**2
        area[:, 0] = sim.searched_cells * cell_m2
        started = n
        collected = 0
        episode_of_env = np.arange(n)
        while collected < config.episodes:
            actions = policy(obs, sim)
            t_before = sim.t.copy()
            obs, _, _, _, info = sim.step(actions)
            steps_done += n
            done = info["done"]
            live = ~done
            area[live, sim.t[live]] = sim.searched_cells[live] * cell_m2
            if not done.any():
                continue
            ids = np.flatnonzero(done)
            extra = policy.episode_info(ids)
            for j, i in enumerate(ids):
                ep = dict(zip(EPISODE_FIELDS, sim.episode[i]))
                area[i, t_before[i] + 1] = ep["searched_m2"]
                if episode_of_env[i] < config.episodes:
                    row = {
                        "method": config.method, "alpha": float(extra["alpha"][j]), "world": world.name,
                        "seed": seed, "episode": int(episode_of_env[i]), "searched_m2": ep["searched_m2"],
                        "time_s": ep["duration_s"], "search_speed": ep["search_speed"], "coverage": ep["coverage"],
                        "path_m": ep["path_m"], "collisions": int(ep["collisions"]),
                        "decisions": int(extra["decisions"][j]), "exhausted": bool(extra["exhausted"][j]),
                    }
                    rows.append(row)
                    curves.append(area[i].copy())
                    collected += 1
                    if on_episode is not None:
                        on_episode(row)
                # the env has reset: a new episode, numbered after those started
                episode_of_env[i] = started
                started += 1
                area[i] = np.nan
                area[i, 0] = sim.searched_cells[i] * cell_m2
    order = sorted(range(len(rows)), key=lambda k: (rows[k]["world"], rows[k]["episode"]))
    return EvalResult([rows[k] for k in order], np.array([curves[k] for k in order]), steps_done,
                      time.perf_counter() - t0)
