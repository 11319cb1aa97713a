"""Tiny worlds and configs for the deep-RL tests (one torch thread)."""

import numpy as np
import pytest
import torch

from toolkit.rl.config import TrainConfig
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

torch.set_num_threads(1)

#: Short episodes, 16 beams, two 8 x 8 crop scales: every code path, little time.
SIM = SimConfig(max_steps=20, lidar_beams=16, crop_size=8, crop_scales=(1, 2))


def room(name, split="train", difficulty=0.0, size=20):
    g = np.ones((size, size), np.uint8)
    g[1:-1, 1:-1] = 0
    g[size // 2, 3: size // 2] = 1  # a wall to walk round
    return World(g, 0.5, (0.0, 0.0), (1.5, 1.5, 0.0), name=name, kind="urban", split=split, difficulty=difficulty)


@pytest.fixture(scope="session")
def banks(tmp_path_factory):
    """A procedural-like bank (train split, two difficulties, two sizes) and a SubT-like one."""
    d = tmp_path_factory.mktemp("rlbanks")
    proc = d / "proc.h5"
    WorldBank([room("easy_a", difficulty=0.2), room("hard_a", difficulty=0.8),
               room("big_easy", difficulty=0.2, size=24), room("test_a", split="test")]).save(proc)
    subt = d / "subt.h5"
    sub = room("subt_a", split="")
    sub.kind = "subt-urban"
    WorldBank([sub]).save(subt)
    return proc, subt


def tiny_config(banks, **kw) -> TrainConfig:
    proc, subt = banks
    base = dict(worlds=str(proc), subt_worlds=str(subt), envs=8, iterations=2, seed=1, sim=SIM, stagger=False,
                checkpoint_every=1)
    base.update(kw)
    from toolkit.rl.config import PPOConfig
    from toolkit.rl.curriculum import CurriculumConfig

    base.setdefault("ppo", PPOConfig(num_steps_per_env=8, num_mini_batches=2))
    base.setdefault("curriculum", CurriculumConfig(held_out=()))
    return TrainConfig(**base)


def tiny_yaml(banks, path):
    """A training config file on the tiny banks that every CLI test trains: 6 envs, 2
    iterations of 10 steps, a checkpoint per iteration."""
    import yaml

    proc, subt = banks
    path.write_text(yaml.safe_dump({
        "worlds": str(proc), "subt_worlds": str(subt), "envs": 6, "iterations": 2, "checkpoint_every": 1,
        "sim": SIM.to_dict(), "ppo": {"num_steps_per_env": 10, "num_mini_batches": 2},
        "curriculum": {"held_out": []},
    }))
    return path


def collect_decisions(proc, out, *settings: str):
    """``autosearch collect --decisions 8`` of camera frontier at alpha 0.25 on the train
    split of bank ``proc`` (2 episodes of 30 steps, 16 beams, a decision every 5 steps),
    with ``--set`` ``settings``, into ``out``: the CLI's result."""
    from typer.testing import CliRunner

    from cli import app

    sets = [a for s in settings for a in ("--set", s)]
    return CliRunner().invoke(app, ["collect", "--worlds", str(proc), "--split", "train", "--method", "camera-frontier",
                                    "--alpha", "0.25", "--decisions", "8", "--episodes", "2", "--envs", "2",
                                    "--max-steps", "30", "--beams", "16", "--set", "decisions.interval=5", *sets,
                                    "--threads", "1", "--out", str(out)])
