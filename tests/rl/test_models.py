"""The recurrent actor-critic: the update's replay of a rollout gives the outputs the
policy acted with, and its export carries the memory explicitly."""

import pytest
import torch
from rsl_rl.utils import resolve_class, split_and_pad_trajectories
from tensordict import TensorDict

from tests.rl.conftest import SIM
from toolkit.rl.config import ModelConfig, TrainConfig, rsl_rl_config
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
    from toolkit.errors import AutosearchError

    with pytest.raises(AutosearchError, match="model.rnn 'rnn1': use none, gru or lstm"):
        ModelConfig(rnn="rnn1")
