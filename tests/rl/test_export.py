"""Exported policies act as --method ppo / ppo-safe on the Gymnasium observation as it
is, safety stop included (onnxruntime runs the files)."""

import contextlib
import dataclasses
import io
import json

import numpy as np
import pytest
import torch

from tests.rl.conftest import SIM, tiny_config
from toolkit.errors import AutosearchError
from toolkit.frontier.passage import MapCheck
from toolkit.rl.export import export_policy
from toolkit.rl.exported import TorchSafetyStop
from toolkit.rl.method import PPOPolicy
from toolkit.rl.trainer import Trainer
from toolkit.sim import observation
from toolkit.sim.batch import BatchSim
from toolkit.sim.safety import SafetyStop
from toolkit.worldgen.bank import WorldBank

ort = pytest.importorskip("onnxruntime")


@pytest.fixture(scope="module")
def runs(banks, tmp_path_factory):
    """One PPO iteration behind the safety stop, and one without it."""
    out = {}
    for name, safe in (("safe", True), ("plain", False)):
        run = tmp_path_factory.mktemp(name)
        with contextlib.redirect_stdout(io.StringIO()):
            Trainer(tiny_config(banks, iterations=1, safety_stop=safe), run).train(1)
        out[name] = str(run / "checkpoints" / "latest.pt")
    return out


def worst_difference(path, checkpoint, banks, safety: bool) -> tuple[float, int]:
    """Largest |ONNX action - PPOPolicy action| over a 60-step rollout of 6 envs fed the
    observations as the Gymnasium env holds them; with the steps whose speed the stop cut."""
    # random starts: many begin facing a wall near by, where the stop acts
    sim = BatchSim(WorldBank.load(banks[0]), dataclasses.replace(SIM, random_start=True), num_envs=6, seed=2)
    policy = PPOPolicy(sim, checkpoint, safety=safety)
    if safety:
        # the file holds the scan's stop; the method's check of each step against the
        # robot's map (toolkit.frontier.passage, tests/frontier/test_passage.py) needs
        # a map the file does not have
        assert isinstance(policy.safety, MapCheck)
        policy.safety = policy.safety.stop
    session = ort.InferenceSession(str(path))
    obs, worst = sim.reset(), 0.0
    for _ in range(60):
        expected = policy.act(obs, sim)
        stored = observation.encode(obs, levels=observation.crop_levels(SIM.crop_pooling))
        action = session.run(None, stored)[0]
        assert action.dtype == np.float32 and action.shape == (6, 2)
        worst = max(worst, float(np.abs(action - expected).max()))
        obs, *_ = sim.step(expected)
    return worst, policy.safety.stopped if policy.safety else 0


@pytest.mark.parametrize("run, safety, method", [
    ("safe", None, "ppo"),  # trained behind the stop: it comes with the policy
    ("plain", True, "ppo-safe"),  # added on request
    ("plain", None, "ppo"),
    ("safe", False, "the policy alone"),  # dropped on request only
])
def test_onnx_acts_as_the_method(runs, banks, tmp_path, run, safety, method):
    info = export_policy(runs[run], tmp_path / "p.onnx", "onnx", safety)
    with_stop = (run == "safe") if safety is None else safety
    assert info["safety_stop"] is with_stop and info["trained_with_safety_stop"] is (run == "safe")
    worst, stopped = worst_difference(tmp_path / "p.onnx", runs[run], banks, safety=with_stop)
    print(f"{run} policy, {method}: max |ONNX - method| {worst:.1e}, speed cut on {stopped} of 360 steps")
    assert worst <= 1e-5, method
    if with_stop:
        assert stopped > 0  # the stop acted, and the file did the same
    import onnx

    model = onnx.load(str(tmp_path / "p.onnx"))
    assert json.loads(model.metadata_props[0].value)["safety_stop"] is with_stop
    assert ("no safety stop" in model.doc_string) is not with_stop


def test_the_torch_stop_is_the_numpy_stop(banks):
    stop = SafetyStop(SIM)
    torch_stop = TorchSafetyStop(stop)
    rng = np.random.default_rng(0)
    lidar = rng.uniform(0.0, 0.1, (4000, SIM.lidar_beams)).astype(np.float32)  # within 10 m: often cut
    lidar[::7] = rng.uniform(0.0, 1.0, (len(lidar[::7]), SIM.lidar_beams))
    actions = np.stack([rng.uniform(0, SIM.v_max, len(lidar)), rng.uniform(-SIM.w_max, SIM.w_max, len(lidar))], 1)
    expected = stop(lidar, actions)
    got = torch_stop(torch.from_numpy(lidar), torch.from_numpy(actions)).numpy()
    assert np.abs(got - expected).max() <= 1e-12
    turned = (np.abs(expected[:, 1]) == SIM.w_max) & (np.abs(actions[:, 1]) < SIM.w_max)
    assert 0.9 * len(lidar) > turned.sum() > 100  # both branches of the stuck rule, many times


def test_a_discrete_policy_has_no_stop_to_export(banks, tmp_path):
    from toolkit.rl.config import ModelConfig

    cfg = tiny_config(banks, iterations=1, model=ModelConfig(actions="discrete"),
                      sim=SIM.__class__(**{**SIM.to_dict(), "discrete_actions": True}))
    run = tmp_path / "run"
    run.mkdir()
    with contextlib.redirect_stdout(io.StringIO()):
        Trainer(cfg, run).train(1)
    with pytest.raises(AutosearchError, match="a policy of discrete actions has none"):
        export_policy(run, tmp_path / "p.onnx", "onnx", safety=True)
    info = export_policy(run, tmp_path / "p.onnx", "onnx")
    assert info["output"]["dtype"] == "int64"
    sim = BatchSim(WorldBank.load(banks[0]), cfg.sim, num_envs=4, seed=0)
    obs = sim.reset()
    stored = observation.encode(obs, levels=observation.crop_levels(False))
    action = ort.InferenceSession(str(tmp_path / "p.onnx")).run(None, stored)[0]
    assert np.array_equal(action, PPOPolicy(sim, str(run)).act(obs, sim))
