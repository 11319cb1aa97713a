"""One rank of the 2-rank training test (``test_distributed.py``), started by torchrun:
trains a tiny config (rank 0 writing episodes.csv and checkpoints into ``OUT``) and writes, per iteration, a hash
of its actor's and critic's parameters (computed here, not by the trainer) to
``OUT.rank<R>.json``.

Usage: python -m torch.distributed.run --standalone --nproc-per-node 2 distributed_worker.py PROC SUBT OUT
"""

import hashlib
import json
import os
import sys

import torch

torch.set_num_threads(1)


def main(proc: str, subt: str, out: str) -> None:
    from pathlib import Path

    from tests.rl.conftest import tiny_config
    from toolkit.rl import distributed
    from toolkit.rl.trainer import Trainer

    lead = distributed.from_env().lead
    if lead:
        Path(out).mkdir()
    trainer = Trainer(tiny_config((proc, subt), envs=6), Path(out) if lead else None, log=lead)
    seen: list[dict] = []
    own: list[int] = []  # this rank's episodes for episodes.csv
    record_episodes = trainer._record
    trainer._record = lambda records: (own.append(int(sum(r["full"] for r in records))), record_episodes(records))

    def record(stats) -> None:
        nets = (trainer.alg.actor, trainer.alg.critic)
        flat = torch.cat([p.detach().flatten().double() for m in nets for p in m.parameters()])
        seen.append({"iteration": stats.iteration, "params": hashlib.sha256(flat.numpy().tobytes()).hexdigest(),
                     "env_steps": stats.env_steps, "mean_reward": stats.mean_reward, "own_episodes": sum(own)})

    trainer.train(3, on_iteration=record)
    with open(f"{out}.rank{os.environ['RANK']}.json", "w") as f:
        json.dump(seen, f)


if __name__ == "__main__":
    sys.path.insert(0, os.getcwd())
    main(*sys.argv[1:4])
