"""The Gymnasium envs: spaces equal the datasets', the three autoreset modes, Gymnasium's
own checker and wrappers, the registered id with keyword settings."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from tests.rl.conftest import SIM, room
from toolkit.dataset import schema
from toolkit.errors import AutosearchError
from toolkit.gym_env import SearchEnv, SearchVectorEnv, gym_space
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank

SAME, NEXT, DISABLED = AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED


def corridor(name="corridor"):
    """A 1.5 m corridor: random actions soon hit a wall (episodes of every length)."""
    g = np.ones((8, 40), np.uint8)
    g[3:6, 1:-1] = 0
    from toolkit.worldgen.world import World

    return World(g, 0.5, (0.0, 0.0), (1.0, 2.25, 0.0), name=name, split="train")


@pytest.fixture()
def bank_file(tmp_path):
    path = tmp_path / "bank.h5"
    WorldBank([room("a"), room("b"), room("c", split="test"), corridor()]).save(path)
    return path


def test_spaces_equal_the_datasets_and_same_step_keeps_the_final_observation():
    env = SearchVectorEnv([room("a"), room("b")], SIM, num_envs=3, seed=1, autoreset_mode=SAME)
    assert env.metadata["autoreset_mode"] is SAME
    assert env.single_observation_space == gym_space(schema.observation_space(SIM))
    assert env.single_action_space == gym.spaces.Box(np.array([0.0, -1.25], np.float32),
                                                     np.array([0.6, 1.25], np.float32), dtype=np.float32)
    obs, info = env.reset()
    assert obs["map"].dtype == np.uint8 and obs["map"].shape == (3, 2, 8, 8)
    assert env.observation_space.contains(obs)
    ended = 0
    for _ in range(45):
        obs, reward, term, trunc, infos = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and reward.shape == (3,)
        if "_final_obs" in infos:
            done = infos["_final_obs"]
            assert np.array_equal(done, term | trunc) and np.array_equal(done, infos["_search"])
            for i in np.flatnonzero(done):
                assert env.single_observation_space.contains(infos["final_obs"][i])
                assert infos["final_obs"][i]["time"][0] > 0  # the final observation, not a reset one
            assert infos["final_info"]["search"]["duration_s"][done].min() > 0
            ended += int(done.sum())
        assert (obs["time"][term | trunc] == 0).all()  # reset in the same step
    assert ended >= 3


def test_next_step_is_the_default_and_resets_on_the_following_step():
    env = SearchVectorEnv([corridor()], SIM, num_envs=2, seed=0)
    assert env.metadata["autoreset_mode"] is NEXT
    env.reset(seed=4)
    ahead = np.array([[0.6, 0.0], [0.0, 0.0]])  # env 0 drives into the corridor's end, env 1 stands
    for t in range(SIM.max_steps):
        obs, reward, term, trunc, infos = env.step(ahead)
        if term[0] or trunc[1]:
            break
    assert trunc[1] and t == SIM.max_steps - 1  # env 1 times out at step 20
    assert obs["time"][1, 0] == 1.0  # its final observation is returned
    assert infos["_search"][1] and infos["search"]["duration_s"][1] == SIM.max_steps * SIM.dt
    obs, reward, term, trunc, infos = env.step(ahead)
    # the step after: env 1 is reset (its action ignored, no reward, no flags)
    assert obs["time"][1, 0] == 0.0 and reward[1] == 0.0 and not term[1] and not trunc[1]
    assert "search" not in infos or not infos["_search"][1]


def test_disabled_waits_for_a_masked_reset():
    env = SearchVectorEnv([room("a")], SIM, num_envs=2, seed=0, autoreset_mode="Disabled")
    env.reset()
    stand = np.zeros((2, 2))
    for _ in range(SIM.max_steps):
        obs, reward, term, trunc, infos = env.step(stand)
    assert trunc.all()
    obs, reward, *_ = env.step(stand)  # finished envs wait
    assert (obs["time"] == 1.0).all() and (reward == 0).all()
    obs, _ = env.reset(options={"reset_mask": np.array([True, False])})
    assert obs["time"][:, 0].tolist() == [0.0, 1.0]
    obs, *_ = env.step(stand)
    assert obs["time"][:, 0].tolist() == [np.float32(1 / SIM.max_steps), 1.0]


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


def test_the_single_env_passes_gymnasiums_checker_and_numbers_episodes_like_the_driver(bank_file):
    env = SearchEnv(str(bank_file), dataclasses.replace(SIM, random_start=True), world_names=["a", "corridor"])
    with pytest.warns(UserWarning, match="symmetric and normalized"):  # (v, w) in physical units, on purpose
        check_env(env, skip_render_check=True)
    first, _ = env.reset(seed=7)
    again, _ = env.reset(seed=7)
    assert all(np.array_equal(first[k], again[k]) for k in first)
    worlds = [env.sim.world[0]]
    for _ in range(3):
        env.reset()
        worlds.append(env.sim.world[0])
    assert worlds == [0, 1, 0, 1]  # episode k on world k mod W
    # episode 1 of seed 7 starts where the rollout driver's episode 1 of seed 7 does
    from toolkit.rollout.driver import run_episodes

    starts = []
    run_episodes(env.worlds, env.config, [0, 1], 7, 2, make_policy=lambda sim: _Stand(),
                 on_episode=lambda e: starts.append(e.start))
    env.reset(seed=7)
    env.reset()
    assert tuple(env.sim.pose[0].tolist()) in starts
    obs, reward, term, trunc, info = env.step(np.zeros(2, np.float32))
    assert env.observation_space.contains(obs) and isinstance(reward, float)
    for _ in range(SIM.max_steps - 1):
        obs, reward, term, trunc, info = env.step(np.zeros(2, np.float32))
    assert trunc and info["search"]["duration_s"] == SIM.max_steps * SIM.dt
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2, np.float32))


class _Stand:
    """A policy that stands still (the driver's protocol)."""

    def begin_episodes(self, env_ids, streams):
        pass

    def act(self, obs, sim):
        return np.zeros((sim.num_envs, 2))

    def episode_info(self, env_ids):
        from toolkit.policy import EPISODE_INFO

        return {f: np.full(len(env_ids), np.nan) for f in EPISODE_INFO}


def test_gymnasium_wrappers_on_next_step(bank_file):
    w = gym.make_vec("autosearch/Search-v0", num_envs=3, worlds=bank_file, world_names=["corridor"], sim=SIM)
    assert isinstance(w.unwrapped, SearchVectorEnv)
    w = gym.wrappers.vector.FilterObservation(w, ["lidar", "map", "time"])
    w = gym.wrappers.vector.FlattenObservation(w)
    w = gym.wrappers.vector.DtypeObservation(w, np.float32)
    w = gym.wrappers.vector.NormalizeObservation(w)
    w = gym.wrappers.vector.RecordEpisodeStatistics(gym.wrappers.vector.ClipAction(w))
    obs, _ = w.reset(seed=2)
    assert obs.shape == (3, 16 + 2 * 8 * 8 + 1) and obs.dtype == np.float32
    lengths = []
    for _ in range(60):
        obs, reward, term, trunc, infos = w.step(w.action_space.sample() * 3)  # out of bounds: clipped
        assert np.isfinite(obs).all()
        if "episode" in infos:
            done = infos["_episode"]
            # Gymnasium's count of steps equals the simulator's duration
            assert np.array_equal(infos["episode"]["l"][done], np.rint(infos["search"]["duration_s"][done] / SIM.dt))
            lengths += infos["episode"]["l"][done].tolist()
    assert len(lengths) >= 3 and min(lengths) >= 1


def test_gymnasium_wrappers_on_same_step(bank_file):
    env = gym.make_vec("autosearch/Search-v0", num_envs=2, worlds=str(bank_file), world_names=["corridor"],
                       sim=SIM.to_dict(), autoreset_mode=SAME)
    with pytest.raises(ValueError, match="Expected autoreset_mode to be NEXT_STEP or DISABLED"):
        gym.wrappers.vector.FlattenObservation(env)  # Gymnasium's own refusal of this mode
    w = gym.wrappers.vector.RecordEpisodeStatistics(gym.wrappers.vector.NormalizeReward(
        gym.wrappers.vector.ClipAction(env)))
    w.reset(seed=0)
    seen = 0
    for _ in range(60):
        _, _, term, trunc, infos = w.step(w.action_space.sample())
        if "episode" in infos:
            done = infos["_episode"]
            assert np.array_equal(done, infos["_final_obs"])
            assert np.array_equal(infos["episode"]["l"][done], np.rint(infos["search"]["duration_s"][done] / SIM.dt))
            seen += int(done.sum())
    assert seen >= 2


def test_make_and_make_vec_take_keyword_settings(bank_file):
    env = gym.make("autosearch/Search-v0", worlds=str(bank_file), sim={"max_steps": 30, "lidar_beams": 8,
                                                                       "crop_size": 4})
    base = env.unwrapped
    assert isinstance(base, SearchEnv) and base.config == SimConfig(max_steps=30, lidar_beams=8, crop_size=4)
    assert [w.name for w in base.worlds] == ["a", "b", "corridor"]  # the train split (c is a test world)
    obs, _ = env.reset(seed=0)
    assert obs["lidar"].shape == (8,) and obs["map"].shape == (1, 4, 4)
    vec = gym.make_vec("autosearch/Search-v0", num_envs=2, worlds=bank_file, world_names=["c", "a"],
                       sim=SimConfig(max_steps=5), seed=3)
    assert vec.unwrapped.settings.world_names == ("c", "a") and vec.unwrapped.settings.seed == 3
    vec.reset()
    assert vec.unwrapped.sim.world.tolist() == [0, 1]
    sync = gym.make_vec("autosearch/Search-v0", num_envs=2, vectorization_mode="sync", worlds=bank_file,
                        split="test", sim={"max_steps": 5})
    obs, _ = sync.reset(seed=0)
    assert obs["lidar"].shape == (2, 36)


@pytest.mark.parametrize("settings, message", [
    ({"sim": {"max_step": 5}}, r"unknown setting\(s\) max_step in autosearch/Search-v0 settings\.sim"),
    ({"sim": {"max_steps": "many"}}, "sim.max_steps must be an integer"),
    ({"sim": 5}, "sim must be a mapping of settings"),
    ({"split": "val"}, "split 'val': use train, test"),
    ({"world_names": ["nowhere"]}, r"world\(s\) 'nowhere' not in"),
    ({"worlds": "missing.h5"}, "world bank 'missing.h5' not found"),
    ({"colour": "red"}, r"unknown setting\(s\) colour"),
    ({"autoreset_mode": "later"}, "autoreset_mode 'later': use one of NextStep, SameStep, Disabled"),
])
def test_bad_settings_are_one_line(bank_file, settings, message):
    kwargs = {"worlds": str(bank_file), **settings}
    with pytest.raises(AutosearchError, match=message) as err:
        gym.make_vec("autosearch/Search-v0", num_envs=1, **kwargs)
    assert "\n" not in str(err.value)


def test_the_single_env_renders_rgb_frames(bank_file):
    env = gym.make("autosearch/Search-v0", worlds=bank_file, world_names=["a"], sim=SIM, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (20, 20, 3)  # one pixel per cell of the 20 x 20 room
    with pytest.raises(AutosearchError, match="the vector env does not render"):
        gym.make_vec("autosearch/Search-v0", num_envs=2, worlds=bank_file, render_mode="rgb_array")


def test_step_before_reset_and_a_bad_env_count_are_errors():
    env = SearchVectorEnv([room("a")], SIM, num_envs=2)
    with pytest.raises(gym.error.ResetNeeded, match="call reset"):  # not a -200 'collision' out of nothing
        env.step(np.zeros((2, 2)))
    env.reset(seed=0)
    _, reward, terminated, _, _ = env.step(np.zeros((2, 2)))
    assert not terminated.any() and (reward > -200).all()
    for count in (True, 0, 2.0, 100_000_000):
        with pytest.raises(AutosearchError, match=rf"num_envs must be an integer from 1 to 65,536, got {count!r}"):
            SearchVectorEnv([room("a")], SIM, num_envs=count)
