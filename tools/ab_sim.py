"""Compare the simulator's speed of two or more checkouts on this machine, in one run.

Each checkout's ``BatchSim`` steps in its own interpreter (its own numba cache), on the
benchmark worlds of ``autosearch bench sim`` (without artifacts), with random actions.
The interpreters take turns, ``--batch`` steps each (who goes first alternates), so
that load from other jobs falls on all alike; each gets N over its median step time,
and the ratio to the first checkout. A checkout is a folder holding ``toolkit/``, e.g.
a worktree of an older commit; ``PATH@RES`` runs it at another cell size than
``--resolution``:

    git worktree add ../autosearch-old 1e9e2e6
    python tools/ab_sim.py ../autosearch-old . --envs 1024 --beams 36
    python tools/ab_sim.py .@0.5 .@0.1 --envs 256     # what 0.1 m cells cost

The checkouts run the same worlds and actions (the generators are deterministic);
commits older than ``bench sim --resolution`` run at 0.5 m only.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

# Runs inside each checkout: only APIs that every commit since the benchmark's first has.
_WORKER = """
import dataclasses, sys, time
import numba, numpy as np
n, beams, crop, threads = (int(v) for v in sys.argv[1:5])
res = float(sys.argv[5])
numba.set_num_threads(threads)
from toolkit.sim.batch import BatchSim
from toolkit.sim.bench import bench_worlds
from toolkit.sim.config import SimConfig
worlds = bench_worlds() if res == 0.5 else bench_worlds(resolution=res)
worlds = [dataclasses.replace(w, artifacts=()) if hasattr(w, "artifacts") else w for w in worlds]
sim = BatchSim(worlds, SimConfig(lidar_beams=beams, crop_size=crop), num_envs=n, seed=0, num_threads=threads,
               world_ids=np.arange(n) % len(worlds))
rng = np.random.default_rng(0)
c = sim.config
actions = [np.stack([rng.uniform(c.v_min, c.v_max, n), rng.uniform(-c.w_max, c.w_max, n)], axis=1)
           for _ in range(50)]
sim.reset()
for a in actions[:5]:
    sim.step(a)
print("ready", flush=True)
k = 0
for line in sys.stdin:
    times = []
    for _ in range(int(line)):
        t0 = time.perf_counter()
        sim.step(actions[k % len(actions)])
        times.append(time.perf_counter() - t0)
        k += 1
    print(" ".join(repr(t) for t in times), flush=True)
"""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkouts", nargs="+", help="folders holding toolkit/, each PATH or PATH@RES (the first is "
                                               "the reference)")
    p.add_argument("--envs", type=int, default=1024)
    p.add_argument("--beams", type=int, default=36)
    p.add_argument("--crop-size", type=int, default=32)
    p.add_argument("--threads", type=int, default=1, help="numba threads of every checkout")
    p.add_argument("--resolution", type=float, default=0.5, help="cell size of the worlds, m (0.5 for old checkouts)")
    p.add_argument("--rounds", type=int, default=60, help="turns per checkout")
    p.add_argument("--batch", type=int, default=10, help="steps per turn")
    args = p.parse_args(argv)
    runs = []  # (label, folder, resolution)
    for spec in args.checkouts:
        path, _, res = spec.rpartition("@") if "@" in spec else (spec, "", "")
        folder = Path(path)
        if not (folder / "toolkit" / "sim" / "batch.py").is_file():
            print(f"error: {folder} holds no toolkit/sim/batch.py: give the root of a checkout", file=sys.stderr)
            return 2
        try:
            cell = float(res) if res else args.resolution
        except ValueError:
            cell = 0.0
        if not 0.05 <= cell <= 1.0:
            print(f"error: {spec}: give a cell size between 0.05 and 1 m after @", file=sys.stderr)
            return 2
        runs.append((spec, folder, cell))
    env = dict(os.environ, OMP_NUM_THREADS=str(args.threads))
    procs = []
    try:
        for spec, folder, cell in runs:
            proc = subprocess.Popen(
                [sys.executable, "-c", _WORKER, str(args.envs), str(args.beams), str(args.crop_size), str(args.threads),
                 str(cell)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=folder.resolve(),
                env=dict(env, PYTHONPATH=str(folder.resolve())))
            if proc.stdout.readline().strip() != "ready":
                print(f"error: the simulator of {spec} did not start (run it alone to see why)", file=sys.stderr)
                return 1
            procs.append(proc)
        times: list[list[float]] = [[] for _ in procs]
        for r in range(args.rounds):
            order = range(len(procs)) if r % 2 == 0 else reversed(range(len(procs)))
            for i in order:
                procs[i].stdin.write(f"{args.batch}\n")
                procs[i].stdin.flush()
                times[i] += [float(t) for t in procs[i].stdout.readline().split()]
    finally:
        for proc in procs:
            proc.stdin.close()
            proc.wait()
    medians = [float(np.median(t)) for t in times]
    print(f"N={args.envs}, {args.beams} beams, crops {args.crop_size}, {args.threads} numba thread(s), "
          f"{args.rounds} x {args.batch} steps each")
    for (spec, _, cell), m in zip(runs, medians):
        print(f"{spec:40s} {cell:g} m  median step {1e3 * m:7.2f} ms  {args.envs / m:9,.0f} env-steps/s  "
              f"x{medians[0] / m:.2f} of the first")
    return 0


if __name__ == "__main__":
    sys.exit(main())
