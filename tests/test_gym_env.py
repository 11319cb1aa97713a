"""The Gymnasium vector-env view: spaces equal the datasets', observations inside them,
same-step autoreset with the final observation kept."""

import gymnasium as gym
import numpy as np

from tests.rl.conftest import SIM, room
from toolkit.dataset import schema
from toolkit.gym_env import SearchVectorEnv, gym_space
from toolkit.sim.config import SimConfig


def test_spaces_equal_the_datasets_and_observations_fit():
    env = SearchVectorEnv([room("a"), room("b")], SIM, num_envs=3, seed=1)
    assert env.single_observation_space == gym_space(schema.observation_space(SIM))
    assert env.single_action_space == gym.spaces.Box(np.array([0.0, -1.25], np.float32),
                                                     np.array([0.6, 1.25], np.float32), dtype=np.float32)
    obs, info = env.reset()
    assert obs["map"].dtype == np.uint8 and obs["map"].shape == (3, 2, 8, 8)
    assert env.observation_space.contains(obs)
    for _ in range(25):
        obs, reward, term, trunc, infos = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and reward.shape == (3,)
        if "_final_obs" in infos:
            done = infos["_final_obs"]
            assert np.array_equal(done, term | trunc)
            for i in np.flatnonzero(done):
                assert env.single_observation_space.contains(infos["final_obs"][i])
                assert infos["final_obs"][i]["time"][0] > 0  # the final observation, not a reset one
            assert infos["final_info"]["episode"]["duration_s"][done].min() > 0
        assert (obs["time"][term | trunc] == 0).all()  # reset in the same step


def test_discrete_actions():
    cfg = SimConfig(**{**SIM.to_dict(), "discrete_actions": True})
    env = SearchVectorEnv([room("a")], cfg, num_envs=2)
    assert env.single_action_space == gym.spaces.Discrete(7)
    env.reset(seed=3)
    obs, *_ = env.step(np.array([6, 0]))
    assert np.allclose(obs["last_action"], [[1.0, 0.0], [0.5, 1.0]])  # (0.6, 0) and (0.3, 1.25) scaled


def test_pooled_crops_are_codes_of_shares_inside_the_space():
    # crop_pooling: the 1 m crop (scale 2 of 0.5 m cells) holds shares x 200, declared
    # by the space (high 200) and equal to the simulator's values x 200.
    cfg = SimConfig(**{**SIM.to_dict(), "crop_pooling": True})
    env = SearchVectorEnv([room("a")], cfg, num_envs=2, seed=1)
    assert env.single_observation_space == gym_space(schema.observation_space(cfg))
    assert env.single_observation_space["searched"].high.max() == 200
    obs, _ = env.reset()
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert np.array_equal(obs["searched"], np.rint(env.sim.obs["searched"] * 200).astype(np.uint8))
    assert np.isin(obs["searched"][:, 1], (50, 100, 150)).any()
