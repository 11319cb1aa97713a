"""Typed settings: every value checked against its field's type, unknown keys named."""

import dataclasses

import pytest

from toolkit.errors import AutosearchError
from toolkit.rollout.config import RolloutConfig
from toolkit.settings import from_mapping, to_plain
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
