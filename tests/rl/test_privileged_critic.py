"""A selector's privileged critic (``selector.privileged_critic``): the critic alone reads
the world's reachable area and what of it is left, computed from the simulator's ground
truth; training, the dataset warm start and evaluation run with it."""

import numpy as np
import pytest
import torch
import yaml
from typer.testing import CliRunner

from cli import app
from tests.rl.conftest import SIM, tiny_yaml
from toolkit.rl.config import load_train_config, rsl_rl_config
from toolkit.rl.decisions import SelectorDriver, privileged_features
from toolkit.rl.selector import CandidateSelector
from toolkit.rl.selector_config import SelectorConfig
from toolkit.sim.batch import BatchSim
from toolkit.worldgen.bank import WorldBank

runner = CliRunner()

SELECTOR = {"method": "camera-frontier", "alpha": 0.25, "candidates": 8, "dim": 16, "heads": 2, "layers": 1,
            "interval": 5, "privileged_critic": True}


def test_privileged_features_are_the_reachable_area_and_what_is_left():
    got = privileged_features(np.array([877.0, 50.0]), np.array([300.0, 60.0]))
    np.testing.assert_allclose(got, [[8.77, 5.77], [0.5, 0.0]], rtol=1e-6)
    assert got.dtype == np.float32


def test_the_driver_observes_them_from_the_simulators_ground_truth(banks):
    sim = BatchSim(WorldBank.load(banks[0]), SIM, num_envs=3, seed=0)
    obs = sim.reset()
    driver = SelectorDriver(sim, SelectorConfig(**{k: v for k, v in SELECTOR.items()}))
    driver.begin_episodes(np.arange(3))
    for _ in range(4):
        obs, *_ = sim.step(driver.act(sim))
    td = driver.observe(sim, np.ones(3, bool))
    reach = sim.store.reachable_m2[sim.world]
    searched = sim.searched_cells * sim.store.res[sim.world] ** 2
    assert (searched > 0).all()
    np.testing.assert_allclose(td["privileged"].numpy(), np.stack([reach, reach - searched], 1) / 100, rtol=1e-5)


def test_only_the_critic_reads_them(banks, tmp_path):
    config = tiny_yaml(banks, tmp_path / "c.yaml")
    data = yaml.safe_load(config.read_text())
    data["selector"] = SELECTOR
    config.write_text(yaml.safe_dump(data))
    rl = rsl_rl_config(load_train_config(config))
    assert rl["obs_groups"]["actor"] == ["candidates", "candidate_mask", "decision"]
    assert rl["obs_groups"]["critic"] == ["candidates", "candidate_mask", "decision", "privileged"]
    torch.manual_seed(0)
    obs = {"candidates": torch.randn(4, 8, 16), "candidate_mask": torch.ones(4, 8), "decision": torch.randn(4, 4),
           "privileged": torch.randn(4, 2)}
    from tensordict import TensorDict

    obs = TensorDict(obs, batch_size=[4])
    critic = CandidateSelector(obs, rl["obs_groups"], "critic", 1, dim=16, heads=2, layers=1)
    actor = CandidateSelector(obs, rl["obs_groups"], "actor", 1, dim=16, heads=2, layers=1,
                              distribution_cfg=rl["actor"]["distribution_cfg"])
    other = obs.clone()
    other["privileged"] = obs["privileged"] + 5.0
    assert not torch.allclose(critic(obs), critic(other))
    assert torch.equal(actor.scores(obs), actor.scores(other))


@pytest.mark.parametrize("warm", ["online", "dataset"])
def test_a_selector_with_a_privileged_critic_trains_and_evaluates(banks, tmp_path, warm):
    config = tiny_yaml(banks, tmp_path / "c.yaml")
    data = yaml.safe_load(config.read_text())
    data["selector"] = SELECTOR
    data["ppo"] = {"num_steps_per_env": 4, "num_mini_batches": 2}
    args = []
    if warm == "online":
        data["warm_start"] = {"expert_decisions": 4, "epochs": 2, "batch_size": 8}
    else:
        out = tmp_path / "dec-v0"
        r = runner.invoke(app, ["collect", "--method", "camera-frontier", "--alpha", "0.25", "--decisions", "8",
                                "--set", "decisions.interval=5", "--worlds", str(banks[0]), "--split", "train",
                                "--episodes", "1", "--envs", "3", "--max-steps", str(SIM.max_steps), "--beams",
                                str(SIM.lidar_beams), "--threads", "1", "--out", str(out)])
        assert r.exit_code == 0, r.output
        data["warm_start"] = {"epochs": 2, "batch_size": 8}
        args = ["--warm-start", str(out)]
    config.write_text(yaml.safe_dump(data))
    run = tmp_path / "run"
    r = runner.invoke(app, ["train", "--config", str(config), "--out", str(run), "--threads", "1", "--torch-threads",
                            "1", *args])
    assert r.exit_code == 0, r.output
    assert "finished: 2 iterations" in r.stdout
    r = runner.invoke(app, ["eval", "--worlds", str(banks[0]), "--split", "test", "--method", "ppo-frontier",
                            "--checkpoint", str(run), "--episodes", "1", "--threads", "1", "--out", str(tmp_path / "ev")])
    assert r.exit_code == 0, r.output
