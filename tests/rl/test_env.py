"""The rsl-rl adapter: what PPO stores is what it acted on, time-outs, episode logs,
action scaling."""

import numpy as np
import pytest
import torch
from rsl_rl.algorithms import PPO

from tests.rl.conftest import SIM, room, tiny_config
from toolkit.rl.bc import to_groups
from toolkit.rl.config import rsl_rl_config
from toolkit.rl.env import SearchVecEnv, policy_to_sim, sim_to_policy
from toolkit.sim import observation
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World


def test_action_scaling_by_hand():
    c = SimConfig(v_min=0.1, v_max=0.5, w_max=2.0)
    a = np.array([[-1.0, -1.0], [1.0, 1.0], [0.0, 0.5], [3.0, -7.0]])
    # v = 0.1 + (a0 + 1) / 2 * 0.4, w = a1 * 2, after clipping to [-1, 1]
    assert np.allclose(policy_to_sim(a, c), [[0.1, -2.0], [0.5, 2.0], [0.3, 1.0], [0.5, -2.0]])
    assert np.allclose(sim_to_policy(policy_to_sim(a[:3], c), c), a[:3])
    d = SimConfig(discrete_actions=True)
    assert policy_to_sim(np.array([[2.0], [6.4], [-1.0], [9.0]]), d).tolist() == [2, 6, 0, 6]


def make_env(n=4, max_steps=12):
    sim = BatchSim([room("a"), room("b")], SimConfig(**{**SIM.to_dict(), "max_steps": max_steps}), num_envs=n,
                   seed=3)
    return SearchVecEnv(sim, reward_scale=0.5)


def test_observation_groups_mirror_the_simulator():
    env = make_env()
    obs = env.get_observations()
    sim_obs = env.sim.obs
    assert obs["lidar"].shape == (4, 16) and obs["crops"].shape == (4, 4, 8, 8) and obs["state"].shape == (4, 3)
    assert np.array_equal(obs["crops"][:, :2].numpy(), sim_obs["map"])
    assert np.array_equal(obs["crops"][:, 2:].numpy(), sim_obs["searched"])
    assert np.array_equal(obs["state"][:, :2].numpy(), sim_obs["last_action"])
    assert np.array_equal(obs["state"][:, 2:].numpy(), sim_obs["time"])


@pytest.mark.parametrize("pooled", [False, True])
def test_a_stored_observation_reaches_a_policy_as_the_env_gives_it(pooled):
    # dataset codes -> decode -> BC's groups equal the env's groups of the same state
    sim = BatchSim([room("a")], SimConfig(**{**SIM.to_dict(), "crop_pooling": pooled, "crop_scales": (1, 4)}),
                   num_envs=3, seed=2)
    env = SearchVecEnv(sim)
    for _ in range(5):
        td, *_ = env.step(torch.rand(3, 2) * 2 - 1)
    levels = observation.crop_levels(pooled)
    stored = observation.encode(sim.obs, levels=levels)
    assert stored["map"].dtype == np.uint8
    groups = to_groups(observation.decode(stored, levels))
    for g in ("lidar", "crops", "state"):
        assert torch.equal(groups[g], td[g]), g


def test_ppo_stores_the_observation_it_acted_on(banks):
    # rsl-rl copies the acted-on observation into storage only after the next step: with
    # one shared buffer it would store the next observation instead (the aliasing trap).
    env = make_env()
    cfg = tiny_config(banks)
    rl = rsl_rl_config(cfg)
    rl["multi_gpu"] = None
    alg = PPO.construct_algorithm(env.get_observations(), env, rl, "cpu")
    obs = env.get_observations()
    seen = []
    with torch.inference_mode():
        for _ in range(rl["num_steps_per_env"]):
            seen.append(obs.clone())
            actions = alg.act(obs)
            obs, rewards, dones, extras = env.step(actions)
            alg.process_env_step(obs, rewards, dones, extras)
    stored = alg.storage.observations
    for t, o in enumerate(seen):
        for key in ("lidar", "crops", "state"):
            assert torch.equal(stored[key][t], o[key]), (t, key)
    assert not torch.equal(stored["state"][0], stored["state"][1])  # time moved on


def test_time_outs_dones_rewards_and_logs():
    env = make_env(max_steps=5)
    still = torch.tensor([[-1.0, 0.0]] * 4)  # v = 0, w = 0: no collision, the episode times out
    for t in range(1, 6):
        obs, rewards, dones, extras = env.step(still)
        last = t == 5
        assert dones.tolist() == [int(last)] * 4 and extras["time_outs"].tolist() == [last] * 4
        assert torch.equal(rewards, torch.from_numpy(env.sim.reward) * 0.5)
    log = extras["log"]
    assert torch.allclose(log["length_s"], torch.full((4,), 2.5))
    assert torch.equal(log["collision"], torch.zeros(4))
    assert torch.allclose(log["search_rate"], log["searched_m2"] / 2.5)
    assert [r["steps"] for r in env.finished] == [5] * 4 and all(r["full"] for r in env.finished)
    assert [r["world"] for r in env.finished] == [0, 1, 0, 1]
    # the envs reset: the next observation is a new episode's first
    assert torch.equal(obs["state"][:, 2], torch.zeros(4))


def test_a_collision_terminates_without_time_out():
    env = make_env(n=1, max_steps=200)
    full_speed = torch.tensor([[1.0, 0.0]])
    for _ in range(200):
        _, rewards, dones, extras = env.step(full_speed)
        if dones[0]:
            break
    assert dones[0] == 1 and not extras["time_outs"][0]
    assert rewards[0] == pytest.approx(SIM.collision_penalty * 0.5)
    assert env.finished[-1]["collision"] and extras["log"]["collision"].tolist() == [1.0]


def test_staggered_first_episodes_are_shorter_and_marked():
    env = make_env(n=2, max_steps=6)
    env.sim.stagger(np.array([4, 0]))
    obs = env.restart_observations()
    assert obs["state"][:, 2].tolist() == pytest.approx([4 / 6, 0.0])
    still = torch.tensor([[-1.0, 0.0]] * 2)
    for _ in range(2):
        env.step(still)
    assert [(r["env"], r["steps"], r["full"]) for r in env.finished] == [(0, 2, False)]
    assert env.finished[0]["search_rate"] == pytest.approx(env.finished[0]["searched_m2"] / 1.0)  # 2 steps of budget


def test_training_behind_the_safety_stop_never_collides():
    # full speed ahead: without the stop the robot hits the wall of its 10 m room
    sim = BatchSim([room("a")], SimConfig(**{**SIM.to_dict(), "max_steps": 200}), num_envs=2, seed=3)
    env = SearchVecEnv(sim, safety=True)
    full = torch.tensor([[1.0, 0.05]] * 2)
    for _ in range(200):
        _, _, dones, extras = env.step(full)
        assert not (dones.bool() & ~extras["time_outs"]).any()
    assert env.safety.stopped > 0


def test_artifact_bonus_is_added_once_per_artifact_found():
    from toolkit.worldgen.artifacts import Artifact

    # a 20 m corridor along x; the robot starts at x = 1.5 facing +x; an artifact at
    # x = 8.25 enters the 5 m camera range when the robot passes x = 3.25
    g = np.ones((12, 40), np.uint8)
    g[1:-1, 1:-1] = 0
    world = World(g, 0.5, (0.0, 0.0), (1.5, 3.0, 0.0), name="c", artifacts=(Artifact("Gas", 8.25, 3.25),))
    cfg = SimConfig(**{**SIM.to_dict(), "max_steps": 20})
    plain = SearchVecEnv(BatchSim([world], cfg, num_envs=1), reward_scale=0.5)
    bonus = SearchVecEnv(BatchSim([world], cfg, num_envs=1), reward_scale=0.5, artifact_bonus=100.0)
    forward = torch.tensor([[1.0, 0.0]])  # v_max straight ahead
    diffs = []
    for _ in range(19):
        _, r0, _, _ = plain.step(forward)
        _, r1, _, _ = bonus.step(forward)
        diffs.append(float(r1[0] - r0[0]))
    # 0.6 m/s for 0.5 s: x = 1.5 + 0.3 k; the cell centre (8.25, 3.25) is within 5 m of
    # (x, 3.0) once 6.75 - 0.3 k <= 4.994, i.e. from step k = 6
    assert diffs == [0.0] * 5 + [50.0] + [0.0] * 13  # 100 x reward_scale 0.5, once
    _, _, _, extras = bonus.step(forward)  # step 20: the time limit
    assert extras["log"]["artifacts_found"].tolist() == [1.0] and bonus.finished[-1]["artifacts_found"] == 1


def test_train_config_refuses_a_negative_bonus(banks):
    from toolkit.errors import AutosearchError

    with pytest.raises(AutosearchError, match="artifact_bonus must be 0 or more"):
        tiny_config(banks, artifact_bonus=-1.0)
    assert tiny_config(banks).artifact_bonus == 0.0


def test_the_guide_ends_the_state_and_begins_again_with_each_episode():
    from toolkit.frontier.guide import DIM, FrontierGuide, GuideConfig

    sim = BatchSim([room("a"), room("b")], SimConfig(**{**SIM.to_dict(), "max_steps": 5}), num_envs=3, seed=3)
    guide = FrontierGuide(sim, GuideConfig(method="camera-frontier", replan_interval=50))
    env = SearchVecEnv(sim, guide=guide)
    state = env.get_observations()["state"]
    assert state.shape == (3, 3 + DIM) and torch.equal(state[:, 3:], torch.from_numpy(guide.out))
    assert (state[:, 6] == 1).all() and torch.allclose(state[:, 3] ** 2 + state[:, 4] ** 2, torch.ones(3))
    assert (guide.planner.decisions == 1).all()
    slow = torch.tensor([[-0.8, 0.3]] * 3)
    for t in range(1, 6):
        obs, _, dones, _ = env.step(slow)
        assert torch.equal(obs["state"][:, 3:], torch.from_numpy(guide.out))
    # the episodes timed out at step 5: every planner began afresh and planned once
    assert dones.all() and (guide.planner.decisions == 1).all()


def test_a_guide_with_discrete_actions_is_refused(banks):
    from toolkit.errors import AutosearchError
    from toolkit.frontier.guide import GuideConfig
    from toolkit.rl.config import ModelConfig

    with pytest.raises(AutosearchError, match="guide needs continuous actions"):
        tiny_config(banks, guide=GuideConfig(method="camera-frontier"), model=ModelConfig(actions="discrete"),
                    sim=SimConfig(**{**SIM.to_dict(), "discrete_actions": True}))
