"""The observation layout: the simulator's buffers, the stored codes and the policy
groups, checked against values written out by hand."""

import dataclasses

import numpy as np
import pytest

from toolkit.dataset import schema
from toolkit.sim import observation
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World

SIM = SimConfig(max_steps=20, lidar_beams=16, crop_size=8, crop_scales=(1, 2))


def room():
    g = np.ones((20, 20), np.uint8)
    g[1:-1, 1:-1] = 0
    return World(g, 0.5, (0.0, 0.0), (1.5, 1.5, 0.0), name="room")


def test_the_simulator_fills_the_declared_keys_shapes_and_dtypes():
    sim = BatchSim([room()], SIM, num_envs=3)
    obs = sim.reset()
    fields = observation.fields(SIM)
    assert tuple(fields) == observation.KEYS == ("last_action", "lidar", "map", "searched", "time")
    assert set(obs) == set(fields)
    for key, f in fields.items():
        assert obs[key].shape == (3, *f.shape) and obs[key].dtype == np.dtype(f.dtype), key
        assert (obs[key] >= np.min(f.low)).all() and (obs[key] <= np.max(f.high)).all(), key
    assert fields["map"].shape == (2, 8, 8) and fields["lidar"].shape == (16,)
    assert sim.observe() is sim.obs


def test_stored_fields_are_codes_with_their_true_bounds():
    stored = observation.fields(SIM, stored=True)
    assert stored["map"] == observation.Field((2, 8, 8), "uint8", 0, 2)
    assert stored["searched"] == observation.Field((2, 8, 8), "uint8", 0, 1)
    assert observation.fields(dataclasses.replace(SIM, crop_pooling=True), stored=True)["searched"].high == 200
    assert stored["lidar"] == observation.Field((16,), "float32", 0.0, 1.0)
    assert tuple(observation.fields(dataclasses.replace(SIM, crop_size=0))) == ("last_action", "lidar", "time")
    space = schema.observation_space(SIM)["subspaces"]
    assert list(space) == sorted(stored)
    assert space["map"]["dtype"] == "uint8" and np.max(space["map"]["high"]) == 2 and space["map"]["shape"] == [2, 8, 8]
    # last_action's lower bound of v is v_min / v_max (0 here), of w -1
    assert space["last_action"]["low"] == [0.0, -1.0]


def test_encode_decode_observations():
    obs = {"map": np.array([[0.0, 0.5, 1.0]], np.float32), "searched": np.array([[0.0, 1.0, 1.0]], np.float32),
           "lidar": np.array([[0.25, 1.0]], np.float32)}
    stored = observation.encode(obs)
    assert stored["map"].dtype == np.uint8 and stored["map"].tolist() == [[0, 1, 2]]
    assert stored["searched"].dtype == np.uint8 and stored["searched"].tolist() == [[0, 1, 1]]
    back = observation.decode(stored)
    for key in obs:
        assert back[key].dtype == np.float32 and np.array_equal(back[key], obs[key])


def test_pooled_codes_decode_to_the_simulators_values():
    # The simulator rounds a pooled share to float32(q) / float32(200); every q of
    # 0..200 is stored as code q and decoded to the same float32, bit for bit.
    levels = observation.crop_levels(True)
    q = np.arange(201)
    value = (q.astype(np.float32) / np.float32(200))[None]
    stored = observation.encode({"searched": value}, levels=levels)
    assert stored["searched"].tolist() == [q.tolist()] and stored["searched"].dtype == np.uint8
    back = observation.decode(stored, levels)
    assert back["searched"].dtype == np.float32
    assert np.array_equal(back["searched"].view(np.uint32), value.view(np.uint32))


def test_encode_writes_rows_in_place():
    out = {"map": np.zeros((2, 3, 1), np.uint8), "time": np.zeros((2, 3, 1), np.float32)}
    observation.encode({"map": np.array([[1.0]], np.float32), "time": np.array([[0.25]], np.float32)}, out,
                       (np.array([1]), np.array([2])))
    assert out["map"][1, 2, 0] == 2 and out["map"].sum() == 2 and out["time"][1, 2, 0] == 0.25


def hand_obs(n=2, k=2, s=3):
    r = np.random.default_rng(0)
    return {"lidar": r.random((n, 5), dtype=np.float32), "map": r.random((n, k, s, s), dtype=np.float32),
            "searched": r.random((n, k, s, s), dtype=np.float32), "last_action": r.random((n, 2), dtype=np.float32),
            "time": r.random((n, 1), dtype=np.float32)}


def test_groups_join_map_then_searched_and_action_time_guide():
    obs = hand_obs()
    guide = np.array([[1, 2, 3, 4], [5, 6, 7, 8]], np.float32)
    g = observation.groups(obs, guide, guide_dim=4)
    assert set(g) == {"lidar", "crops", "state"}
    assert np.array_equal(g["lidar"], obs["lidar"])
    assert g["crops"].shape == (2, 4, 3, 3)
    assert np.array_equal(g["crops"][:, :2], obs["map"]) and np.array_equal(g["crops"][:, 2:], obs["searched"])
    assert np.array_equal(g["state"][:, :2], obs["last_action"]) and np.array_equal(g["state"][:, 2], obs["time"][:, 0])
    assert g["state"][1, 3:].tolist() == [5, 6, 7, 8]
    # a guided policy's state without the guide's values reads zeros there; unguided: none
    assert observation.groups(obs, None, guide_dim=4)["state"][:, 3:].tolist() == [[0] * 4] * 2
    assert observation.groups(obs)["state"].shape == (2, 3)


def test_groups_without_crops_and_group_shapes():
    obs = {k: v for k, v in hand_obs().items() if k not in observation.CROP_KEYS}
    assert observation.groups(obs)["crops"].shape == (2, 0, 0, 0)
    assert observation.group_shapes(SIM, 4) == {"lidar": (16,), "crops": (4, 8, 8), "state": (7,)}
    assert observation.policy_groups(SIM) == ["lidar", "crops", "state"]
    assert observation.policy_groups(dataclasses.replace(SIM, crop_size=0)) == ["lidar", "state"]


def test_write_groups_fills_preallocated_buffers_from_the_simulator():
    sim = BatchSim([room()], SIM, num_envs=2)
    obs = sim.reset()
    bufs = observation.group_buffers(SIM, 2, guide_dim=0)
    observation.write_groups(obs, bufs)
    ref = observation.groups(obs)
    for key in bufs:
        assert np.array_equal(bufs[key], ref[key]), key


def test_spec_mismatch_names_each_field_that_changes_meaning():
    assert observation.spec_mismatch(SIM.to_dict(), SIM) == []
    other = dataclasses.replace(SIM, dt=0.25, lidar_beams=32)
    assert observation.spec_mismatch(SIM.to_dict(), other, "checkpoint", "here") == [
        "lidar_beams=16 (checkpoint) vs 32 (here)", "dt=0.5 (checkpoint) vs 0.25 (here)"]
    # a setting that does not change what is observed (the robot's size) is not a mismatch
    assert observation.spec_mismatch(SIM.to_dict(), dataclasses.replace(SIM, robot_radius=0.3)) == []


@pytest.mark.parametrize("key", observation.SPEC_FIELDS)
def test_every_spec_field_is_a_simulator_setting(key):
    assert key in SIM.to_dict()
