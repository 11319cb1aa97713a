"""``guide-follower``: its action from the guide's values by hand, and whole episodes
through the rollout driver (no collision, rooms searched, the guide's figures)."""

import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.evaluate.config import EvalConfig
from toolkit.evaluate.runner import run_eval
from toolkit.frontier.follower import TURN_GAIN, GuideFollower, follow_action
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

SIM = SimConfig(max_steps=120, lidar_beams=36, crop_size=0)


def rooms() -> World:
    """Two 9 x 9.5 m rooms joined by a 2 m door: the follower must find the door."""
    g = np.ones((21, 40), np.uint8)
    g[1:-1, 1:19] = 0
    g[1:-1, 21:-1] = 0
    g[9:13, 19:21] = 0
    return World(g, 0.5, (0.0, 0.0), (2.0, 5.0, 0.0), name="rooms")


def test_action_by_hand():
    s = np.sqrt(0.5)
    values = np.array([[1, 0, 0.3, 1],      # straight ahead: full speed, no turn
                       [s, s, 0.3, 1],      # 45 deg left: v_max cos 45, w = 2 * pi / 4 = 1.57 -> w_max
                       [0, -1, 0.3, 1],     # abeam to the right: turn on the spot at -w_max
                       [s, -s, 0.3, 0],     # no goal: stop
                       [np.cos(0.2), np.sin(0.2), 0.5, 1]], np.float32)  # 0.2 rad left: w = 0.4
    a = follow_action(values, v_max=0.6, w_max=1.25)
    np.testing.assert_allclose(a, [[0.6, 0], [0.6 * s, 1.25], [0, -1.25], [0, 0], [0.6 * np.cos(0.2), 2 * 0.2]],
                               atol=1e-6)
    assert TURN_GAIN == 2.0


def test_follower_finds_the_door_and_never_collides(tmp_path):
    bank = tmp_path / "b.h5"
    WorldBank([rooms()]).save(bank)
    cfg = EvalConfig(method="guide-follower", worlds=str(bank), episodes=3, envs=3, sim=SimConfig(
        **{**SIM.to_dict(), "random_start": True}))
    res = run_eval(cfg, WorldBank.load(bank))
    searched = np.array([r["searched_m2"] for r in res.rows])
    # reachable: 173 m², one room alone 9 x 9.5 = 85.5 m²; measured 143, 150 and 164 m²
    # in 60 s, so every robot went through the door
    assert all(r["collisions"] == 0 for r in res.rows)
    assert (searched > 100).all(), searched
    assert all(r["alpha"] == 0.5 and r["decisions"] > 0 for r in res.rows)


def test_follower_draws_the_guide_s_path_and_refuses_discrete_actions(tmp_path):
    sim = BatchSim(WorldBank([rooms()]), SIM, num_envs=1, seed=0)
    obs = sim.reset()
    f = GuideFollower(sim)
    f.begin_episodes(np.arange(1), np.zeros(1, np.uint64))
    a = f.act(obs, sim)
    assert a.shape == (1, 2) and f.guide.config.lookahead == 1.0  # a guided policy's default
    assert len(f.overlays(0, sim)) == 2  # the path and the goal
    with pytest.raises(AutosearchError, match="guide-follower drives continuous"):
        EvalConfig(method="guide-follower", sim=SimConfig(discrete_actions=True))
