"""Tiny literal worlds and small datasets collected once per session."""

import shutil

import numpy as np
import pytest

from toolkit.dataset.collect import collect
from toolkit.dataset.config import CollectConfig
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

#: Short episodes, few beams, two crop scales: every code path, little time.
SIM = SimConfig(max_steps=20, lidar_beams=16, crop_size=12, crop_scales=(1, 2), random_start=True)


def two_rooms(name="rooms"):
    g = np.ones((24, 40), np.uint8)
    g[1:-1, 1:19] = 0
    g[1:-1, 21:-1] = 0
    g[10:14, 19:21] = 0  # a 2 m door
    return World(g, 0.5, (0.0, 0.0), (2.0, 2.0, 0.0), name=name)


def corridor(name="corridor"):
    g = np.ones((12, 48), np.uint8)
    g[4:8, 1:-1] = 0  # a 2 m wide corridor: random actions soon hit a wall
    g[1:11, 40:47] = 0
    return World(g, 0.5, (0.0, 0.0), (1.5, 3.0, 0.0), name=name)


def config(bank_file, **kw) -> CollectConfig:
    base = dict(method="camera-frontier", alpha_range=(0.25, 0.75), worlds=str(bank_file), episodes=6, envs=3,
                seed=3, sim=SIM)
    base.update(kw)
    return CollectConfig(**base)


def collect_to(path, bank_file, **kw):
    cfg = config(bank_file, **kw)
    return collect(cfg, WorldBank.load(bank_file, names=list(cfg.world_names) or None), path, argv=["test"])


@pytest.fixture(scope="session")
def bank_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("banks") / "tiny.h5"
    WorldBank([two_rooms(), corridor()]).save(path)
    return path


@pytest.fixture(scope="session")
def cfe_dataset(tmp_path_factory, bank_file):
    """Camera frontier, 6 episodes over two worlds, 3 envs."""
    path = tmp_path_factory.mktemp("ds") / "cfe-v0"
    collect_to(path, bank_file)
    return path


@pytest.fixture(scope="session")
def random_dataset(tmp_path_factory, bank_file):
    """Random actions (collisions), 8 episodes, 4 envs."""
    path = tmp_path_factory.mktemp("ds") / "rnd-v0"
    collect_to(path, bank_file, method="random", episodes=8, envs=4, seed=5)
    return path


@pytest.fixture()
def cfe_copy(cfe_dataset, tmp_path):
    """A private copy of the CFE dataset, to break."""
    dst = tmp_path / "cfe-v0"
    shutil.copytree(cfe_dataset, dst)
    return dst
