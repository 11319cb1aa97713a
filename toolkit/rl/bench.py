"""Training speed: env-steps/s of the full PPO loop (collection + update) and the split
between simulator, inference (acting and storing) and the update, the simulator's share
split again by the parts of the env's step (``toolkit.rl.step_parts``) and the Python
between them; median over timed iterations after warm-up."""

from __future__ import annotations

import contextlib
import io
from typing import Any

import numba
import numpy as np
import torch

from toolkit.rl.config import TrainConfig
from toolkit.rl.trainer import Trainer
from toolkit.settings import to_plain


def run_bench(cfg: TrainConfig, iterations: int = 5, warmup: int = 2) -> dict[str, Any]:
    with contextlib.redirect_stdout(io.StringIO()):
        trainer = Trainer(cfg, None, log=False)
    for _ in range(warmup):
        trainer.run_iteration()
    stats = [trainer.run_iteration() for _ in range(iterations)]
    total = np.array([s.sim_s + s.inference_s + s.update_s for s in stats])
    k = int(np.argsort(total)[len(total) // 2])  # the median iteration
    s = stats[k]
    steps = cfg.ppo.num_steps_per_env * cfg.envs * trainer.env.sim_steps_per_step
    decisions = cfg.ppo.num_steps_per_env * cfg.envs if cfg.selector.enabled else None
    count = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    return {
        "envs": cfg.envs, "steps_per_iteration": steps, "iterations": iterations,
        "env_steps_per_s": steps / total[k],
        "decisions_per_s": decisions / total[k] if decisions else None, "sim_s": s.sim_s, "inference_s": s.inference_s, "update_s": s.update_s,
        "sim_share": s.sim_s / total[k], "inference_share": s.inference_s / total[k],
        "update_share": s.update_s / total[k], "parts_s": s.parts,
        "parts_share": {name: t / total[k] for name, t in s.parts.items()},
        "python_s": s.sim_s - sum(s.parts.values()), "python_share": (s.sim_s - sum(s.parts.values())) / total[k],
        "actor_parameters": count(trainer.alg.actor),
        "critic_parameters": count(trainer.alg.critic), "torch_threads": torch.get_num_threads(),
        "numba_threads": numba.get_num_threads(), "model": to_plain(cfg.model),
        "epochs": cfg.ppo.num_learning_epochs, "mini_batches": cfg.ppo.num_mini_batches,
    }
