"""Behaviour cloning recovers a scripted policy from a tiny dataset; targets and
returns by hand."""

import contextlib
import io
import json
import shutil

import numpy as np
import pytest
import torch

from tests.rl.conftest import SIM, room, tiny_config
from toolkit.dataset.collect import collect
from toolkit.dataset.config import CollectConfig
from toolkit.dataset.reader import RolloutReader
from toolkit.errors import AutosearchError
from toolkit.methods import Method, method_names, register
from toolkit.policy import BasePolicy
from toolkit.frontier.guide import DIM, GuideConfig
from toolkit.rl.bc import (behaviour_clone, check_guide, dataset_returns, discounted_returns, discrete_targets, forward,
                          time_major, to_groups, with_guide)
from toolkit.rl.config import ModelConfig, WarmStartConfig
from toolkit.rl.env import sim_to_policy
from toolkit.rl.trainer import Trainer
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank


def scripted_actions(lidar: np.ndarray) -> np.ndarray:
    """Drive on while the way ahead is clear, steer towards the freer side."""
    b = lidar.shape[1]
    v = 0.6 * np.clip((lidar[:, 0] - 0.02) * 20, 0.1, 0.9)
    w = 1.25 * np.clip((lidar[:, b // 4] - lidar[:, 3 * b // 4]) * 10, -0.8, 0.8)
    return np.stack([v, w], axis=1)


class Scripted(BasePolicy):
    def __init__(self, sim):
        pass

    def act(self, obs, sim):
        return scripted_actions(obs["lidar"])


def build_scripted(sim, cfg):
    return Scripted(sim)


if "test-scripted" not in method_names():  # a user's own method, through the registry
    register(Method("test-scripted", "a scripted reactive policy (tests)", "tests.rl.test_bc:build_scripted"))


def rooms_dataset(tmp_path_factory, name: str, **kwargs):
    """12 episodes from random starts in two rooms (``kwargs``: method, expert, seed)."""
    d = tmp_path_factory.mktemp(name)
    bank = d / "b.h5"
    WorldBank([room("a"), room("b", size=24)]).save(bank)
    cfg = CollectConfig(worlds=str(bank), episodes=12, envs=4, sim=SimConfig(**{**SIM.to_dict(), "random_start": True}),
                        **kwargs)
    return collect(cfg, WorldBank.load(bank), d / f"{name}-v0", argv=["test"]).path


@pytest.fixture(scope="module")
def scripted_dataset(tmp_path_factory):
    return rooms_dataset(tmp_path_factory, "scripted", method="test-scripted", seed=2)


def test_bc_recovers_the_scripted_policy(banks, scripted_dataset):
    cfg = tiny_config(banks, warm_start=WarmStartConfig(dataset=str(scripted_dataset)))
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    actor, critic = t.alg.actor, t.alg.critic
    sim_cfg = cfg.sim
    with RolloutReader(scripted_dataset) as r:
        batch = next(r.iter_batches(batch_size=100000, shuffle=False, fields=("observations", "actions")))
    obs, target = to_groups(batch["observations"]), sim_to_policy(batch["actions"], sim_cfg)

    def error() -> float:
        with torch.no_grad():
            return float(np.abs(actor(obs).numpy() - target).mean())

    before = error()
    result = behaviour_clone(actor, critic, str(scripted_dataset), sim_cfg, epochs=60, batch_size=64,
                             learning_rate=3e-3, fit_critic=True, gamma=0.99, reward_scale=0.1)
    after = error()
    # measured: mean |error| in the policy's [-1, 1] units 0.34 -> 0.03 (60 epochs of the
    # dataset's 240 transitions)
    assert result.actor_loss[-1] < result.actor_loss[0] and result.transitions == 60 * len(target)
    assert before > 0.2 and after < 0.08


@pytest.fixture(scope="module")
def dagger_dataset(tmp_path_factory):
    """Random actions on the rooms of ``scripted_dataset``, labelled by the scripted policy."""
    return rooms_dataset(tmp_path_factory, "dagger", method="random", expert="test-scripted", seed=3)


def test_bc_learns_the_expert_s_labels_not_the_actions_taken(banks, scripted_dataset, dagger_dataset):
    # DAgger data: states a random driver visited, labelled by the scripted policy. The
    # actor learns the labels (its error against the script falls), not the random
    # actions; trained on both datasets at once, every transition of each is seen.
    cfg = tiny_config(banks, warm_start=WarmStartConfig(dataset=str(scripted_dataset), extra=(str(dagger_dataset),)))
    assert cfg.warm_start.datasets == [str(scripted_dataset), str(dagger_dataset)]
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    actor, critic = t.alg.actor, t.alg.critic
    with RolloutReader(dagger_dataset) as r:
        batch = next(r.iter_batches(batch_size=100000, shuffle=False, fields=("observations", "actions",
                                                                              "expert_actions")))
    obs = to_groups(batch["observations"])
    script = sim_to_policy(scripted_actions(batch["observations"]["lidar"]), cfg.sim)
    assert np.allclose(sim_to_policy(batch["expert_actions"], cfg.sim), script, atol=1e-6)
    taken = sim_to_policy(batch["actions"], cfg.sim)

    def error(target) -> float:
        with torch.no_grad():
            return float(np.abs(actor(obs).numpy() - target).mean())

    before = error(script)
    result = behaviour_clone(actor, critic, str(dagger_dataset), cfg.sim, epochs=100, batch_size=64,
                             learning_rate=3e-3, fit_critic=True, gamma=0.99, reward_scale=0.1)
    assert result.transitions == 100 * len(script)
    # measured: mean |error| against the script 0.49 -> 0.05; against the random actions 0.71
    assert before > 0.2 and error(script) < 0.08 and error(taken) > 0.3
    with RolloutReader(scripted_dataset) as r:
        n_scripted = r.transitions()
    both = behaviour_clone(actor, critic, cfg.warm_start.datasets, cfg.sim, epochs=2, batch_size=64,
                           learning_rate=1e-3, fit_critic=True, gamma=0.99, reward_scale=0.1)
    assert both.transitions == 2 * (n_scripted + len(script)) and error(script) < 0.08
    with pytest.raises(AutosearchError, match="warm_start.extra needs warm_start.dataset"):
        WarmStartConfig(extra=(str(dagger_dataset),))


def test_bc_of_a_recurrent_actor_on_windows(banks, scripted_dataset):
    """Windows of 10 steps that do not overlap, each from an empty memory."""
    cfg = tiny_config(banks, model=ModelConfig(rnn="gru", rnn_hidden_dim=32))
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    actor, critic = t.alg.actor, t.alg.critic
    with RolloutReader(scripted_dataset) as r:
        batch = next(r.iter_batches(batch_size=100000, shuffle=False, seq_len=10, stride=10,
                                    fields=("observations", "actions")))
    obs = time_major(batch["observations"])  # [10, windows]
    target = sim_to_policy(np.swapaxes(batch["actions"], 0, 1).reshape(-1, 2), cfg.sim).reshape(10, -1, 2)

    def error() -> float:
        with torch.no_grad():
            return float(np.abs(forward(actor, obs).numpy() - target).mean())

    before = error()
    result = behaviour_clone(actor, critic, str(scripted_dataset), cfg.sim, epochs=60, batch_size=40,
                             learning_rate=3e-3, fit_critic=True, gamma=0.99, reward_scale=0.1, seq_len=10)
    after = error()
    # 21 windows from step 0 (an episode cut short by a collision has one or none);
    # each epoch begins its windows at a random step f < 10: windows f, f + 10 while
    # they fit, so most epochs see one window of a 20-step episode. Measured on the
    # windows from step 0: mean |error| 0.33 -> 0.165 (with f = 0 every epoch, 0.066)
    assert target.shape == (10, 21, 2)
    with RolloutReader(scripted_dataset) as r:
        lengths = r.lengths
    starts = [int(np.random.default_rng([0, e]).integers(10)) for e in range(60)]
    assert len(set(starts)) > 1
    assert result.transitions == sum(10 * len(range(f, n - 9, 10)) for f in starts for n in lengths)
    assert result.actor_loss[-1] < result.actor_loss[0] and before > 0.25 and after < 0.6 * before
    with pytest.raises(AutosearchError, match="at most the datasets' longest episode \\(20 steps\\)"):
        behaviour_clone(actor, critic, str(scripted_dataset), cfg.sim, 1, 40, 1e-3, False, 0.99, 0.1, seq_len=64)


def test_discrete_targets_and_returns_by_hand():
    c = SimConfig()
    # (0.6, 0) is action 6; (0.3, 1.2) is nearest (0.3, 1.25), action 0; (0.45, -0.6) is
    # nearest (0.5, -0.5) (distance in (v / 0.6, w / 1.25): (0.083, 0.08) vs (0.083, 0.32))
    assert discrete_targets(np.array([[0.6, 0.0], [0.3, 1.2], [0.45, -0.6]]), c).tolist() == [6, 0, 5]
    # returns: r = (1, 0, 2), gamma 0.5: G2 = 2, G1 = 0 + 1 = 1, G0 = 1 + 0.5 = 1.5
    assert discounted_returns(np.array([1.0, 0.0, 2.0]), 0.5).tolist() == [1.5, 1.0, 2.0]


def test_a_dataset_of_other_sensors_is_refused(banks, scripted_dataset):
    other = SimConfig(**{**SIM.to_dict(), "lidar_beams": 24})
    cfg = tiny_config(banks, sim=other)
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    with pytest.raises(AutosearchError, match="lidar_beams=16 \\(dataset\\) vs 24"):
        behaviour_clone(t.alg.actor, t.alg.critic, str(scripted_dataset), other, 1, 64, 1e-3, False, 0.99, 0.1)


def test_bc_fits_a_feed_forward_critic_beside_a_recurrent_actor(banks, scripted_dataset):
    """``critic_rnn: false``: the critic regresses the windows' returns [L, B] without a
    memory (its features take any batch shape); its error on every window from step 0
    falls."""
    cfg = tiny_config(banks, model=ModelConfig(rnn="gru", rnn_hidden_dim=16, critic_rnn=False))
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    critic = t.alg.critic
    assert t.alg.actor.is_recurrent and not critic.is_recurrent
    with RolloutReader(scripted_dataset) as r:
        batch = next(r.iter_batches(batch_size=100000, shuffle=False, seq_len=10, stride=10,
                                    fields=("observations", "index")))
        returns, offset = dataset_returns(r, 0.99, 0.1)
    obs = time_major(batch["observations"])  # [10, windows]
    rows = offset[batch["index"][:, 0]] + batch["index"][:, 1]
    target = torch.as_tensor(returns[rows[None, :] + np.arange(10)[:, None]])

    def error() -> float:
        with torch.no_grad():
            return float((critic(obs).squeeze(-1) - target).pow(2).mean())

    before = error()
    behaviour_clone(t.alg.actor, critic, str(scripted_dataset), cfg.sim, epochs=60, batch_size=40,
                    learning_rate=3e-3, fit_critic=True, gamma=0.99, reward_scale=0.1, seq_len=10)
    after = error()
    # measured: mean squared error 15.7 -> 4.3 (returns of up to -20 at a collision)
    assert target.shape == (10, 21) and after < 0.5 * before


@pytest.mark.parametrize("rnn", ["none", "gru"])
def test_a_guided_warm_start_leaves_the_guide_unweighted(banks, scripted_dataset, rnn):
    # Datasets hold no guide values: BC sees zeros there, and the weights reading them
    # are zeroed after, so the cloned policy ignores whatever the guide says until PPO
    # teaches it; every other weight is trained as without a guide.
    cfg = tiny_config(banks, guide=GuideConfig(method="camera-frontier"), model=ModelConfig(rnn=rnn, rnn_hidden_dim=8),
                      warm_start=WarmStartConfig(dataset=str(scripted_dataset), seq_len=4))
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    actor, critic = t.alg.actor, t.alg.critic
    assert t.env.get_observations()["state"].shape[1] == 3 + DIM
    width = actor.input_weight().shape[1]
    before = actor.input_weight().detach().clone()
    assert before[:, -DIM:].abs().sum() > 0  # random at first
    behaviour_clone(actor, critic, str(scripted_dataset), cfg.sim, epochs=2, batch_size=64, learning_rate=3e-3,
                    fit_critic=True, gamma=0.99, reward_scale=0.1, seq_len=4, guide=cfg.guide)
    for model in (actor, critic):
        w = model.input_weight()
        assert w.shape[1] == width and (w[:, -DIM:] == 0).all() and (w[:, -DIM - 1] != 0).any()
    assert not torch.equal(actor.input_weight()[:, :-DIM], before[:, :-DIM])  # the rest learned
    with RolloutReader(scripted_dataset) as r:
        batch = next(r.iter_batches(batch_size=32, shuffle=False, fields=("observations",)))
    obs = to_groups(batch["observations"], guide_dim=DIM)
    assert obs["state"].shape == (32, 3 + DIM) and (obs["state"][:, 3:] == 0).all()
    if rnn == "none":  # the guide's values change nothing
        other = obs.clone()
        other["state"][:, 3:] = torch.rand(32, DIM)
        with torch.no_grad():
            assert torch.allclose(actor(obs), actor(other))


@pytest.fixture(scope="module")
def follower_dataset(tmp_path_factory):
    from tests.dataset.test_guide_infos import GUIDE  # registers test-guide-follower

    return rooms_dataset(tmp_path_factory, "follower", method="test-guide-follower", seed=2, guide=GUIDE)


def test_a_warm_start_on_guide_values_learns_to_follow_the_guide(banks, follower_dataset):
    # The follower turns towards the guide's path (w = sin of its bearing, in rad/s).
    # Cloned on the dataset's guide values the policy does so too, and it needs them:
    # the guide hidden (zeros) costs most of its accuracy on w. Nothing is silenced.
    guide = GuideConfig(method="camera-frontier")
    cfg = tiny_config(banks, guide=guide, warm_start=WarmStartConfig(dataset=str(follower_dataset)))
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    actor, critic = t.alg.actor, t.alg.critic
    with RolloutReader(follower_dataset) as r:
        batch = next(r.iter_batches(batch_size=100000, shuffle=False, fields=("observations", "actions", "guide")))
    obs = to_groups(with_guide(batch), guide_dim=DIM)
    assert torch.equal(obs["state"][:, 3:], torch.as_tensor(batch["guide"]))
    turn = sim_to_policy(batch["actions"], cfg.sim)[:, 1]

    def error(o) -> float:
        with torch.no_grad():
            return float(np.abs(actor(o).numpy()[:, 1] - turn).mean())

    before = error(obs)
    behaviour_clone(actor, critic, str(follower_dataset), cfg.sim, epochs=60, batch_size=64, learning_rate=3e-3,
                    fit_critic=False, gamma=0.99, reward_scale=0.1, guide=guide)
    hidden = obs.clone()
    hidden["state"][:, 3:] = 0.0
    after, blind = error(obs), error(hidden)
    # measured: mean |error| of w / w_max 0.43 -> 0.024, and 0.30 with the guide hidden
    assert after < 0.3 * before and blind > 3 * after, (before, after, blind)
    assert (actor.input_weight()[:, -DIM:] != 0).any()


def test_guide_values_of_other_settings_or_none_are_refused(banks, follower_dataset, scripted_dataset, tmp_path):
    guide = GuideConfig(method="camera-frontier")
    assert check_guide([follower_dataset], guide, normalize=True) is True  # statistics from the values
    assert check_guide([scripted_dataset], guide, normalize=False) is False  # zeros, silenced after
    assert check_guide([follower_dataset], GuideConfig(), normalize=True) is False  # no guide: values unused
    with pytest.raises(AutosearchError, match=r"holds another guide's values \(alpha 0.5 \(dataset\) vs 0.3\)"):
        check_guide([follower_dataset], GuideConfig(method="camera-frontier", alpha=0.3), normalize=False)
    with pytest.raises(AutosearchError, match="mix ones with guide values"):
        check_guide([follower_dataset, scripted_dataset], guide, normalize=False)
    from toolkit.rl.run import check_train_out

    cfg = tiny_config(banks, guide=guide, model=ModelConfig(obs_normalization=True),
                      warm_start=WarmStartConfig(dataset=str(scripted_dataset)))
    with pytest.raises(AutosearchError, match="needs model.obs_normalization: false .*collect the datasets with --guide"):
        check_train_out(cfg, tmp_path / "run", force=False)  # before any work
    assert not (tmp_path / "run").exists()


def test_a_dataset_guided_before_the_clearance_existed_holds_the_planners(follower_dataset, tmp_path):
    # its metadata has no guide clearance: it was collected with the planners' 0.02, so
    # a training with the new default (0.3) must refuse it, naming the difference
    old = tmp_path / "old-guided-v0"
    shutil.copytree(follower_dataset, old)
    meta_file = old / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    del meta["guide"]["clearance"]
    meta_file.write_text(json.dumps(meta))
    assert RolloutReader(old).guide["clearance"] == 0.02
    assert check_guide([old], GuideConfig(method="camera-frontier", clearance=0.02), normalize=False) is True
    with pytest.raises(AutosearchError, match=r"clearance 0.02 \(dataset\) vs 0.3"):
        check_guide([old], GuideConfig(method="camera-frontier"), normalize=False)
