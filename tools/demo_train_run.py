"""Write a synthetic training run folder in the format of 'autosearch train' (for
trying 'autosearch plot fig8' before real training runs exist). Its numbers are made
up: a saturating learning curve with noise and early collisions, not results.

    python tools/demo_train_run.py OUT [--episodes N] [--seed S] [--rise K]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from toolkit.rundir import EPISODES, check_output, output_dir, write_episodes, write_manifest  # noqa: E402
from toolkit.sim.config import SimConfig  # noqa: E402

COLUMNS = ("episode", "iteration", "env_steps", "wall_s", "world", "level", "search_speed", "search_rate",
           "searched_m2", "coverage", "collision", "steps")
WORLDS = ("urban_circuit_practice_03", "urban_circuit_01", "urban_circuit_02")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--episodes", type=int, default=6000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rise", type=float, default=1500.0, help="episodes to reach 63 %% of the plateau")
    ap.add_argument("--start", type=float, default=0.3, help="first mean search rate, m²/s")
    a = ap.parse_args()
    out = check_output(a.out, force=True, what="run folder")
    sim = SimConfig()
    rng = np.random.default_rng(a.seed)
    budget = sim.max_steps * sim.dt
    plateau = {"urban_circuit_practice_03": 3.6, "urban_circuit_01": 3.2, "urban_circuit_02": 2.6}
    rows, env_steps = [], 0
    for j in range(a.episodes):
        world = WORLDS[j % len(WORLDS)]
        skill = 1 - np.exp(-j / a.rise)
        p_crash = 0.9 * (1 - skill) + 0.05
        steps = int(rng.integers(4, 400)) if rng.random() < p_crash else sim.max_steps
        rate = max(0.0, a.start + (plateau[world] - a.start) * skill + rng.normal(0, 0.3))
        area = rate * steps * sim.dt * (1.6 if steps < 40 else 1.0)  # short episodes see their first view fast
        env_steps += steps
        rows.append({"episode": j, "iteration": j // 48, "env_steps": env_steps, "wall_s": round(env_steps / 4000, 3),
                     "world": world, "level": min(2, j * 3 // a.episodes), "search_speed": area / (steps * sim.dt),
                     "search_rate": area / budget, "searched_m2": area, "coverage": area / 30000,
                     "collision": steps < sim.max_steps, "steps": steps})
    with output_dir(out) as tmp:
        write_episodes(tmp / EPISODES, COLUMNS, rows)
        write_manifest(tmp, {"kind": "train", "synthetic": True, "seed": a.seed,
                             "config": {"seed": a.seed, "worlds": "data/worlds/subt.h5", "sim": sim.to_dict()},
                             "command": sys.argv, "git_commit": None})
    print(f"wrote {out}: {a.episodes} synthetic training episodes")


if __name__ == "__main__":
    main()
