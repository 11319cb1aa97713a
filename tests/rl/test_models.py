"""The recurrent actor-critic: the update's replay of a rollout gives the outputs the
policy acted with, and its export carries the memory explicitly."""

import pytest
import torch
from rsl_rl.utils import resolve_class, split_and_pad_trajectories
from tensordict import TensorDict

from tests.rl.conftest import SIM
from toolkit.errors import AutosearchError
from toolkit.rl.config import ModelConfig, PPOConfig, TrainConfig, WarmStartConfig, rsl_rl_config
from toolkit.rl.env import observation_buffer
from toolkit.sim.config import SimConfig

N, T = 3, 6


def recurrent_model(rnn: str, actions: str = "continuous"):
    torch.manual_seed(0)
    discrete = actions == "discrete"
    sim = SimConfig(**{**SIM.to_dict(), "discrete_actions": discrete})
    model = ModelConfig(rnn=rnn, rnn_hidden_dim=8, distribution="gaussian", actions=actions)
    rl = rsl_rl_config(TrainConfig(sim=sim, model=model))
    cls, kwargs = resolve_class(dict(rl["actor"]))
    return cls(observation_buffer(SIM, N), rl["obs_groups"], "actor", 1 if discrete else 2, **kwargs).eval()


def random_steps(steps: int) -> TensorDict:
    obs = observation_buffer(SIM, N)
    return TensorDict({k: torch.rand(steps, *v.shape) for k, v in obs.items()}, batch_size=[steps, N])


def pick(state, columns: list[int]):
    """A hidden state's envs ``columns`` (a copy; a pair for an LSTM)."""
    return tuple(x[:, columns].clone() for x in state) if isinstance(state, tuple) else state[:, columns].clone()


def zeros_like(state):
    return tuple(torch.zeros_like(x) for x in state) if isinstance(state, tuple) else torch.zeros_like(state)


def cat_states(parts):
    if isinstance(parts[0], tuple):
        return tuple(torch.cat([p[i] for p in parts], dim=1) for i in range(len(parts[0])))
    return torch.cat(parts, dim=1)


@pytest.mark.parametrize("rnn, actions", [("gru", "continuous"), ("lstm", "continuous"), ("gru", "discrete")])
def test_the_update_replays_the_rollout(rnn, actions):
    """Step by step with env 1's episode ending after step 2 (its memory emptied, as
    rsl-rl does), then the update's path: trajectories split at the end and padded
    (rsl-rl's storage), begun from the states saved at their first steps."""
    model = recurrent_model(rnn, actions)
    with torch.no_grad():
        for obs in random_steps(4):  # a warm-up: the rollout begins with a non-empty memory
            model(obs)
        start = pick(model.get_hidden_state(), list(range(N)))
        seq = random_steps(T)
        dones = torch.zeros(T, N, 1)
        dones[2, 1] = 1
        acted, restart = [], None
        for t in range(T):
            acted.append(model(seq[t]))
            model.reset(dones[t, :, 0])
            if t == 2:
                restart = pick(model.get_hidden_state(), [1])  # zeros: the new episode's memory
        acted = torch.stack(acted)
        padded, masks = split_and_pad_trajectories(seq, dones)
        # trajectories env by env: env 0, env 1 up to its end, env 1 after it, env 2
        saved = cat_states([pick(start, [0, 1]), restart, pick(start, [2])])
        replayed = model(padded, masks=masks, hidden_state=saved)
    assert replayed.shape == (T, N, 1 if actions == "discrete" else 2)
    assert torch.allclose(replayed, acted, atol=1e-5)
    # the memory matters: replaying env 1's second trajectory from its old state differs
    stale = cat_states([pick(start, [0, 1]), pick(start, [1]), pick(start, [2])])
    with torch.no_grad():
        assert not torch.allclose(model(padded, masks=masks, hidden_state=stale)[3:, 1], acted[3:, 1], atol=1e-3)


@pytest.mark.parametrize("rnn", ["gru", "lstm"])
def test_the_exported_module_carries_the_memory(rnn):
    model = recurrent_model(rnn)
    export = model.as_jit().eval()
    seq = random_steps(T)
    memory = torch.zeros(export.memory_shape(N))
    assert memory.shape == ((2 if rnn == "lstm" else 1), N, 8)
    with torch.no_grad():
        for t in range(T):
            action, memory = export(seq[t]["lidar"], seq[t]["crops"], seq[t]["state"], memory)
            assert torch.allclose(action, model(seq[t]), atol=1e-5)


def test_a_feed_forward_model_has_no_memory():
    rl = rsl_rl_config(TrainConfig(sim=SIM))
    assert rl["actor"]["class_name"] == "toolkit.rl.models:SearchModel" and "rnn_type" not in rl["actor"]
    with pytest.raises(AutosearchError, match="model.rnn 'rnn1': use none, gru or lstm"):
        ModelConfig(rnn="rnn1")


def test_recurrent_settings_its_update_cannot_run_are_refused():
    gru = ModelConfig(rnn="gru")
    with pytest.raises(AutosearchError, match="num_mini_batches \\(4\\) must not exceed envs \\(2\\)"):
        TrainConfig(sim=SIM, model=gru, envs=2, ppo=PPOConfig(num_mini_batches=4))
    with pytest.raises(AutosearchError, match="seq_len must be at least 2 with a recurrent model"):
        TrainConfig(sim=SIM, model=gru, warm_start=WarmStartConfig(seq_len=1))
    TrainConfig(sim=SIM, envs=2, ppo=PPOConfig(num_mini_batches=4))  # feed-forward: mini-batches of transitions


@pytest.mark.parametrize("rnn", ["gru", "lstm"])
def test_the_first_update_sees_the_rollouts_log_probabilities(banks, rnn):
    """Through rsl-rl's own storage: before any step of the optimiser, the update's
    replay of a rollout (8 steps, episodes of 20, so some end inside it; a memory
    carried over from the rollout before) gives the log-probabilities of the actions
    as they were sampled."""
    import contextlib
    import io

    from tests.rl.conftest import tiny_config
    from toolkit.rl.trainer import Trainer

    cfg = tiny_config(banks, model=ModelConfig(rnn=rnn, rnn_hidden_dim=8), stagger=True)
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    t.run_iteration()  # a first rollout and update: the next one begins with a memory
    t.collect()
    assert t.alg.storage.dones.any()  # episodes end inside this rollout
    actor = t.alg.actor
    batches = 0
    for batch in t.alg.storage.recurrent_mini_batch_generator(cfg.ppo.num_mini_batches, 1):
        with torch.no_grad():
            actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0], stochastic_output=True)
            logp = actor.get_output_log_prob(batch.actions)
        old = batch.old_actions_log_prob.squeeze(-1)
        assert logp.shape == old.shape == (cfg.ppo.num_steps_per_env, cfg.envs // cfg.ppo.num_mini_batches)
        assert torch.allclose(logp, old, atol=1e-4)
        # without the saved states (an empty memory at each trajectory's start) they differ
        with torch.no_grad():
            actor(batch.observations, masks=batch.masks, hidden_state=zeros_like(batch.hidden_states[0]),
                  stochastic_output=True)
            assert not torch.allclose(actor.get_output_log_prob(batch.actions), old, atol=1e-3)
        batches += 1
    assert batches == cfg.ppo.num_mini_batches


def test_a_feed_forward_critic_beside_a_recurrent_actor_values_the_stored_steps(banks):
    """``critic_rnn: false``: the critic has no memory, and in the update (trajectories
    padded for the actor's replay, unpadded by rsl-rl for the critic) it gives the values
    stored while acting, step for step; the actor still replays its log-probabilities."""
    import contextlib
    import io

    from tests.rl.conftest import tiny_config
    from toolkit.rl.models import RecurrentSearchModel, SearchModel
    from toolkit.rl.trainer import Trainer

    cfg = tiny_config(banks, model=ModelConfig(rnn="gru", rnn_hidden_dim=8, critic_rnn=False), stagger=True)
    with contextlib.redirect_stdout(io.StringIO()):
        t = Trainer(cfg, None, log=False)
    assert isinstance(t.alg.actor, RecurrentSearchModel) and type(t.alg.critic) is SearchModel
    t.run_iteration()
    t.collect()
    assert t.alg.storage.dones.any()
    batches = 0
    for batch in t.alg.storage.recurrent_mini_batch_generator(cfg.ppo.num_mini_batches, 1):
        with torch.no_grad():
            values = t.alg.critic(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[1])
            t.alg.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0],
                        stochastic_output=True)
            logp = t.alg.actor.get_output_log_prob(batch.actions)
        assert values.shape == batch.values.shape == (cfg.ppo.num_steps_per_env, cfg.envs // cfg.ppo.num_mini_batches, 1)
        assert torch.allclose(values, batch.values, atol=1e-5)
        assert torch.allclose(logp, batch.old_actions_log_prob.squeeze(-1), atol=1e-4)
        batches += 1
    assert batches == cfg.ppo.num_mini_batches


def test_the_shipped_training_configs_load():
    from pathlib import Path

    from toolkit.rl.config import load_train_config

    configs = Path(__file__).resolve().parents[2] / "data" / "configs"
    default = load_train_config(configs / "train_default.yaml")
    recurrent = load_train_config(configs / "train_recurrent.yaml")
    assert default.model.rnn == "none" and default.ppo.num_steps_per_env == 32
    assert (recurrent.model.rnn, recurrent.ppo.num_steps_per_env, recurrent.ppo.num_mini_batches) == ("gru", 128, 16)
    assert recurrent.warm_start.dataset == default.warm_start.dataset and recurrent.sim == default.sim
    for name in ("train_smoke.yaml", "train_paper.yaml"):
        assert load_train_config(configs / name).model.rnn == "none"
