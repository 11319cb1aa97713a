"""Typed settings: every value checked against its field's type, unknown keys named."""

import dataclasses

import pytest

from toolkit.errors import AutosearchError
from toolkit.rollout.config import RolloutConfig
from toolkit.settings import config_relative, from_mapping, merge, parse_sets, to_plain
from toolkit.sim.config import SimConfig


@pytest.mark.parametrize("data, message", [
    ({"episodes": "64"}, "episodes must be an integer, got '64'"),
    ({"episodes": 2.5}, "episodes must be an integer, got 2.5"),
    ({"episodes": True}, "episodes must be an integer, got True"),
    ({"seed": None}, "seed must be an integer"),
    ({"sim": "fast"}, "sim must be a mapping of settings"),
    ({"sim": {"origin": [True, False]}}, "unknown setting\\(s\\) origin in cfg.sim"),
    ({"sim": {"max_steps": 10.5}}, "sim.max_steps must be an integer"),
    ({"sim": {"lidar_range": float("nan")}}, "sim.lidar_range must be a finite number"),
    ({"sim": {"random_start": "yes"}}, "sim.random_start must be true or false"),
    ({"alpha_range": 0.5}, "alpha_range must be a list of 2 values"),
    ({"alpha_range": [0.1, 0.2, 0.3]}, "alpha_range must be a list of 2 values"),
    ({"alpha_range": ["a", 0.2]}, "alpha_range\\[0\\] must be a number"),
    ({"world_names": "urban_circuit_01"}, "world_names must be a list of strings"),
    ({"world_names": [1, 2]}, "world_names\\[0\\] must be a string"),
    ({"frontier": {"clearance": "wide"}}, "frontier.clearance must be a number"),
    ({"speed": 9}, "unknown setting\\(s\\) speed"),
])
def test_wrong_types_are_refused_with_the_setting_named(data, message):
    with pytest.raises(AutosearchError, match=message):
        from_mapping(RolloutConfig, data, "cfg")


def test_good_values_are_cast():
    cfg = from_mapping(RolloutConfig, {"episodes": 8.0, "alpha_range": [0, 1], "world_names": ["a", "b"],
                                       "sim": {"max_steps": 50, "crop_scales": [1, 4]}, "checkpoint": None})
    assert cfg.episodes == 8 and cfg.alpha_range == (0.0, 1.0) and cfg.world_names == ("a", "b")
    assert cfg.sim == SimConfig(max_steps=50, crop_scales=(1, 4))
    plain = to_plain(cfg)
    assert plain["alpha_range"] == [0.0, 1.0] and plain["sim"]["crop_scales"] == [1, 4]
    assert from_mapping(RolloutConfig, plain) == cfg  # the saved config reloads to the same
    assert dataclasses.replace(cfg, seed=3).seed == 3


def test_merge_nests_and_skips_none():
    base = {"sim": {"max_steps": 10, "dt": 0.5}, "seed": 1}
    assert merge(base, {"sim": {"max_steps": 20, "dt": None}, "seed": None, "envs": 4}) == {
        "sim": {"max_steps": 20, "dt": 0.5}, "seed": 1, "envs": 4}
    assert base == {"sim": {"max_steps": 10, "dt": 0.5}, "seed": 1}  # unchanged
    assert merge({}, {"sim": {"dt": None, "max_steps": 3}}) == {"sim": {"max_steps": 3}}
    with pytest.raises(AutosearchError, match="sim must be a mapping of settings, got 5"):
        merge({"sim": 5}, {"sim": {"dt": 1.0}})


def test_sets_are_dotted_keys_with_yaml_values():
    assert parse_sets(["sim.lidar_beams=72", "sim.crop_scales=[1, 4]", "frontier.clearance=0.1", "seed=3",
                       "label=a=b"]) == {"sim": {"lidar_beams": 72, "crop_scales": [1, 4]},
                                         "frontier": {"clearance": 0.1}, "seed": 3, "label": "a=b"}
    for bad in ("sim.lidar_beams", "=3", "sim.=3", "sim..x=1"):
        with pytest.raises(AutosearchError, match="give KEY=VALUE"):
            parse_sets([bad])
    with pytest.raises(AutosearchError, match="not valid YAML"):
        parse_sets(["sim.crop_scales=[1, 4"])
    with pytest.raises(AutosearchError, match="set twice"):
        parse_sets(["sim=3", "sim.dt=1"])
    # they reach a config as its file's settings would
    cfg = from_mapping(RolloutConfig, parse_sets(["sim.lidar_beams=72", "episodes=2"]), "cfg")
    assert cfg.sim.lidar_beams == 72 and cfg.episodes == 2


def test_set_null_clears_a_setting_of_the_config(tmp_path):
    # --set warm_start.dataset=null used to be dropped as an option not given, so a
    # config's warm start could not be switched off from the command line
    from toolkit.rl.config import load_train_config

    config = tmp_path / "t.yaml"
    config.write_text("envs: 8\nwarm_start:\n  dataset: d-v0\n  epochs: 3\n")
    cfg = load_train_config(config, {"envs": None}, parse_sets(["warm_start.dataset=null"]))
    assert cfg.warm_start.dataset is None and cfg.warm_start.epochs == 3 and cfg.envs == 8
    assert merge({"a": 1}, {"a": None}, nulls=True) == {"a": None}


def test_relative_paths_of_a_config_are_read_beside_it(tmp_path, monkeypatch):
    conf = tmp_path / "configs"
    (conf / "banks").mkdir(parents=True)
    (conf / "banks" / "w.h5").write_text("")
    (tmp_path / "old.h5").write_text("")
    monkeypatch.chdir(tmp_path)
    data = {"worlds": "banks/w.h5", "checkpoint": "/abs/ckpt.pt", "warm_start": {"dataset": "d-v0", "extra": ["e-v0"]},
            "other": "banks/w.h5"}
    out = config_relative(data, "configs/run.yaml", ["worlds", "checkpoint", "warm_start.dataset",
                                                     "warm_start.extra", "missing.key"])
    assert out["worlds"] == "configs/banks/w.h5" and out["checkpoint"] == "/abs/ckpt.pt"
    # missing everywhere: named beside the config (the documented place)
    assert out["warm_start"] == {"dataset": "configs/d-v0", "extra": ["configs/e-v0"]}
    assert out["other"] == "banks/w.h5" and data["worlds"] == "banks/w.h5"  # other keys, and the input, unchanged
    # a config written before (a path from the current folder that exists there) keeps working
    assert config_relative({"worlds": "old.h5"}, "configs/run.yaml", ["worlds"]) == {"worlds": "old.h5"}
    assert config_relative({"worlds": "../old.h5"}, "configs/run.yaml", ["worlds"]) == {"worlds": "old.h5"}
