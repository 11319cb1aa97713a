"""``NarrowPass``: the safety stop with the guide's way through narrow doorways. Every
step it lets through keeps the robot disc off what the robot's map holds (a slow
reference of the simulator's sub-steps); where the planner has no goal it is the stop
alone; guide-follower gets through a 0.9 m doorway the stop alone keeps it out of.
``MapCheck``, the map's check alone on a costmap of its own, slows a step the scan
lets through."""

import math

import numpy as np
import pytest

from tests.frontier.doors import rooms_with_doors
from toolkit.frontier.follower import GuideFollower
from toolkit.frontier.passage import MapCheck, NarrowPass, safety_stop
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.sim.safety import SafetyStop
from toolkit.worldgen.bank import WorldBank

SIM = SimConfig(max_steps=500, lidar_beams=36, crop_size=0, random_start=True)
ENVS = 6
WALL_X = 5.15  # the middle of the wall between the rooms, m (5 m rooms, 0.1 m walls)


def door_sim(width: float = 0.9, envs: int = ENVS) -> BatchSim:
    """Two rooms of 5 m at 0.05 m cells joined by a doorway ``width`` wide, random starts."""
    return BatchSim(WorldBank([rooms_with_doors(width, 0.05, rooms=2)]), SIM, num_envs=envs, seed=0)


def arc_clearance(sim: BatchSim, env: int, v: float, w: float) -> float:
    """Metres from the nearest cell square the robot's map holds occupied to the
    nearest of the simulator's sub-step poses of the step (v, w) from env ``env``'s
    pose (``toolkit.sim.motion.move``, written out)."""
    c = sim.config
    res, (ox, oy) = float(sim.store.res[sim.world[env]]), sim.store.origin[sim.world[env]]
    n = max(1, math.ceil(abs(v) * c.dt / (c.substep_fraction * res)))
    h = c.dt / n
    x, y, th = (float(a) for a in sim.pose[env])
    poses = []
    for _ in range(n):
        if abs(w) > 1e-12:
            th1 = th + w * h
            x, y = x + v / w * (math.sin(th1) - math.sin(th)), y - v / w * (math.cos(th1) - math.cos(th))
            th = th1
        else:
            x, y = x + v * h * math.cos(th), y + v * h * math.sin(th)
        poses.append(((x - ox) / res, (y - oy) / res))
    gx, gy = np.array(poses).T[:, :, None]
    r, c = np.nonzero(sim.layer(env, "map") == 2)
    dx = np.maximum(np.maximum(c - gx, 0.0), gx - (c + 1))
    dy = np.maximum(np.maximum(r - gy, 0.0), gy - (r + 1))
    return float(np.sqrt(dx * dx + dy * dy).min() * res)


def drive(sim: BatchSim, follower: GuideFollower, steps: int, check=False) -> np.ndarray:
    """bool (envs,): which robots crossed the doorway's wall within ``steps`` (none may
    collide); with ``check``, every forward step keeps the radius from the robot's map."""
    obs = sim.reset()
    follower.begin_episodes(np.arange(sim.num_envs), np.zeros(sim.num_envs, np.uint64))
    side = sim.pose[:, 0] > WALL_X
    crossed = np.zeros(sim.num_envs, bool)
    for _ in range(steps):
        a = follower.act(obs, sim)
        for e in np.flatnonzero(a[:, 0] > 0) if check else ():
            assert arc_clearance(sim, e, a[e, 0], a[e, 1]) >= sim.config.robot_radius - 1e-9
        obs, _, terminated, _, _ = sim.step(a)
        assert not terminated.any()  # a collision ends the episode; the steps are within the time limit
        crossed |= (sim.pose[:, 0] > WALL_X) != side
    return crossed


@pytest.mark.jit_only
def test_every_robot_gets_through_a_0_9_m_doorway_keeping_off_what_its_map_holds():
    sim = door_sim()
    follower = GuideFollower(sim)
    assert isinstance(follower.safety, NarrowPass)
    assert drive(sim, follower, 400, check=True).all()
    assert follower.safety.passed > 0


@pytest.mark.jit_only
def test_behind_the_stop_alone_some_stay_in_their_room():
    # the reason for the pass: the stop keeps 0.45 m from every beam ahead, and the
    # jambs of a 0.9 m doorway lie 0.45 m from its middle (3 of these 6 stayed)
    sim = door_sim()
    follower = GuideFollower(sim)
    follower.safety = SafetyStop(sim.config)
    assert not drive(sim, follower, 400).all()


def test_without_a_goal_it_is_the_stop():
    sim = door_sim(envs=3)
    obs = sim.reset()
    follower = GuideFollower(sim)
    follower.begin_episodes(np.arange(3), np.zeros(3, np.uint64))
    for _ in range(5):
        obs, *_ = sim.step(follower.act(obs, sim))
    follower.guide.observe(sim)
    follower.guide.planner.actions[:] = 0.0  # as a planner with no goal leaves them
    asked = np.array([[0.6, 0.0], [0.6, 0.3], [0.0, 1.0]])
    lidar = np.ones((3, sim.config.lidar_beams), np.float32)
    lidar[0, 0] = 0.4 / sim.config.lidar_range  # a wall 0.4 m ahead: the stop leaves it standing, turning
    got = follower.safety(lidar, asked)
    np.testing.assert_array_equal(got, SafetyStop(sim.config)(lidar, asked))
    assert follower.safety.stop.stuck.tolist() == [True, False, False] and follower.safety.passed == 0
    assert got[0, 0] == 0 and abs(got[0, 1]) == sim.config.w_max and got[1].tolist() == [0.6, 0.3]


def wall_hugger(sim: BatchSim, begin) -> tuple[np.ndarray, np.ndarray]:
    """Turn env 0 once round in its room's middle, so that the LiDAR maps the walls, then
    put it 0.02 m off a mapped cell of the bottom wall, heading along it; ``begin``
    starts the stop's episode. Returns (asked: a turn into the wall, a clear scan)."""
    sim.reset()
    begin(np.arange(1))
    sim.pose[0] = (2.6, 2.6, 0.0)
    for _ in range(12):
        sim.step(np.array([[0.0, sim.config.w_max]]))
    rows, cols = np.nonzero(sim.layer(0, "map") == 2)
    hit = cols[(rows == 1) & (cols > 30) & (cols < 70)][0]  # the bottom wall's face, y 0.05-0.1 m
    sim.pose[0] = ((hit + 0.5) * 0.05, 0.1 + sim.config.robot_radius + 0.02, 0.0)
    return np.array([[0.6, -1.0]]), np.ones((1, sim.config.lidar_beams), np.float32)


@pytest.mark.parametrize("stop", ["guide-follower's", "a policy's without a guide"])
def test_a_turn_into_a_wall_the_scan_does_not_see_ahead_is_slowed(stop):
    # The stop checks only beams ahead (a clear scan here) and lets the step be; the
    # check on the robot's map cuts it, on a guide's costmap or on one of its own
    sim = door_sim(envs=1)
    if stop == "guide-follower's":
        follower = GuideFollower(sim)
        asked, clear = wall_hugger(sim, lambda ids: follower.begin_episodes(ids, np.zeros(len(ids), np.uint64)))
        follower.guide.observe(sim)  # the guide's planner acts on the state first
        check = follower.safety
    else:
        check = safety_stop(sim, map_check=True)
        assert type(check) is MapCheck
        asked, clear = wall_hugger(sim, check.begin_episodes)
    r = sim.config.robot_radius
    np.testing.assert_array_equal(SafetyStop(sim.config)(clear, asked), asked)
    assert arc_clearance(sim, 0, 0.6, -1.0) < r
    got = check(clear, asked)
    assert 0 < got[0, 0] < 0.6 and got[0, 1] == -1.0 and check.slowed == 1
    assert arc_clearance(sim, 0, *got[0]) >= r


def test_the_stop_of_a_robot_without_a_guide_is_the_lidar_s():
    sim = door_sim()
    assert type(safety_stop(sim)) is SafetyStop
