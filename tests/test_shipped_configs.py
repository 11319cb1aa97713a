"""Every config in data/configs loads; the warm start's rollout configs record the sim
settings of the training runs that read them (a dataset must match its trainer's sim)."""

from pathlib import Path

import pytest

from tests.conftest import REPO
from toolkit.dataset.config import build_collect_config
from toolkit.rl.config import load_train_config

CONFIGS = REPO / "data" / "configs"
TRAIN = sorted(p.name for p in CONFIGS.glob("train_*.yaml"))
PROTOCOLS = sorted(p.name for p in CONFIGS.glob("*.yaml") if not p.name.startswith("train_"))


def test_the_lists_are_whole():
    assert {"train_default.yaml", "train_guided.yaml", "train_recurrent.yaml", "train_paper.yaml",
            "train_smoke.yaml"} <= set(TRAIN)
    assert {"bc_cfe.yaml", "dagger_cfe.yaml", "paper.yaml", "heldout_procedural.yaml"} <= set(PROTOCOLS)


@pytest.mark.parametrize("name", TRAIN)
def test_train_configs_load(name):
    assert load_train_config(CONFIGS / name).envs >= 1


@pytest.mark.parametrize("name", PROTOCOLS)
def test_protocols_load(name):
    assert build_collect_config("camera-frontier", CONFIGS / name).episodes >= 1


@pytest.mark.parametrize("name", TRAIN)
def test_train_configs_name_the_shipped_banks_from_any_folder(name, tmp_path, monkeypatch):
    # they used to take the default data/worlds/... of the current folder: train_smoke.yaml
    # run from outside the repository refused for a missing world bank
    monkeypatch.chdir(tmp_path)
    cfg = load_train_config(CONFIGS / name)
    for bank in (cfg.worlds, cfg.subt_worlds):
        assert Path(bank).parent == REPO / "data" / "worlds" and Path(bank).is_file()


@pytest.mark.parametrize("name", PROTOCOLS)
def test_protocols_name_the_shipped_banks_from_any_folder(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = build_collect_config("camera-frontier", CONFIGS / name)
    assert Path(cfg.worlds).parent == REPO / "data" / "worlds" and Path(cfg.worlds).is_file()


def test_dagger_labels_match_the_warm_start():
    train = load_train_config(CONFIGS / "train_default.yaml")
    cfe = build_collect_config("camera-frontier", CONFIGS / "bc_cfe.yaml")
    # the driver is a checkpoint on the command line; any method reads the same settings
    dagger = build_collect_config("random", CONFIGS / "dagger_cfe.yaml", {"expert": "camera-frontier"})
    fields = ("lidar_beams", "crop_size", "crop_resolution", "crop_scales", "crop_pooling", "max_steps", "dt")
    for f in fields:
        assert getattr(dagger.sim, f) == getattr(cfe.sim, f) == getattr(train.sim, f), f
    assert (dagger.worlds, dagger.split, dagger.episodes, dagger.seed) == (cfe.worlds, cfe.split, cfe.episodes, cfe.seed)
    assert dagger.sim.random_start and dagger.expert == "camera-frontier" and dagger.alpha_range == (0.5, 0.5)
    # the expert replans from wherever the policy took the robot and blacklists nothing as late
    assert dagger.frontier.replan_interval == 1 and dagger.frontier.deadline_slack >= 10**6


def test_the_guided_config_is_the_default_plus_its_guide():
    # and its warm start on the guide-follower's rollouts with the guide's values (collect --guide)
    import dataclasses

    guided = load_train_config(CONFIGS / "train_guided.yaml")
    default = load_train_config(CONFIGS / "train_default.yaml")
    assert guided.guide.method == "camera-frontier" and not default.guide.enabled
    # paths in a config are read beside it: datasets/ of the checkout, from any folder
    assert guided.warm_start.dataset == str(REPO / "datasets" / "follower-guided-train-v0")
    assert dataclasses.replace(guided, guide=default.guide, warm_start=default.warm_start) == default
