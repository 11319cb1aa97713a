"""The LiDAR safety stop: caps by hand, and no collision for a policy that drives
blindly ahead."""

import math

import numpy as np
import pytest

from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.sim.safety import SafetyStop
from toolkit.worldgen.world import World


def test_cap_by_hand():
    c = SimConfig(lidar_beams=4, lidar_range=10.0, robot_radius=0.35)
    s = SafetyStop(c, margin=0.05)  # reach 0.4 m
    # beams at 0, 90, 180, 270 degrees; only the one ahead (0°) lies in the corridor
    lidar = np.array([[0.1, 0.02, 0.02, 0.02]])  # 1 m ahead
    assert s.travel(lidar)[0] == pytest.approx(1.0 - 0.4)
    out = s(lidar, np.array([[0.6, 0.0]]))  # straight on (turning, the chord would bring a side beam ahead)
    assert out.tolist() == [[0.6, 0.0]] and s.stopped == 0  # the cap, 0.6 m / 0.5 s = 1.2 m/s, leaves it
    close = np.array([[0.05, 1.0, 1.0, 0.5]])  # 0.5 m ahead: travel 0.1 m, v <= 0.2 m/s
    out = s(close, np.array([[0.6, 0.0]]))
    assert out[0, 0] == pytest.approx(0.2)
    # a beam at 30° and 0.6 m: lateral 0.3 < 0.4, travel 0.6 cos 30 - sqrt(0.4² - 0.3²)
    c12 = SimConfig(lidar_beams=12, lidar_range=10.0, robot_radius=0.35)
    lidar = np.full((1, 12), 1.0)
    lidar[0, 1] = 0.06
    expect = 0.6 * math.cos(math.pi / 6) - math.sqrt(0.4**2 - 0.3**2)
    assert SafetyStop(c12, margin=0.05).travel(lidar)[0] == pytest.approx(expect)


def test_an_arc_is_checked_along_its_chord():
    # 12 beams; a point abeam on the left at 0.38 m: outside the disc (0.35 m), inside
    # the reach (0.4 m). Straight on it does not count (not ahead). Turning left at
    # 1 rad/s for 0.5 s, the step's chord points 0.25 rad left of the heading: the point
    # lies 75.7° off it, 0.368 m aside, and travel is 0.38 cos(75.7°) - sqrt(0.4² -
    # 0.368²) < 0: the robot may not swing into it. Turning right, it lies behind.
    c = SimConfig(lidar_beams=12, lidar_range=10.0, robot_radius=0.35)
    s = SafetyStop(c, margin=0.05)
    lidar = np.full((1, 12), 1.0)
    lidar[0, 3] = 0.038  # beam 3: 90°
    # straight on only the beam dead ahead (10 m) is in the corridor: 10 - 0.4 m
    assert s.travel(lidar)[0] == pytest.approx(9.6)
    assert s.travel(lidar, np.array([1.0]))[0] == 0.0
    assert s.travel(lidar, np.array([-1.0]))[0] > 1.0
    out = s(lidar, np.array([[0.6, 1.0]]))
    assert out[0, 0] == 0.0  # stopped (and turned away by the stop's escape rule)


def test_a_stopped_robot_turns_to_the_freer_side():
    c = SimConfig(lidar_beams=4, lidar_range=10.0)
    s = SafetyStop(c)
    wall_ahead_free_left = np.array([[0.04, 0.9, 0.1, 0.1]])  # beam 1 (90°, left) sees far
    out = s(wall_ahead_free_left, np.array([[0.5, 0.0]]))
    assert out[0, 0] == 0.0 and out[0, 1] == c.w_max
    free_right = np.array([[0.04, 0.1, 0.1, 0.9]])
    assert s(free_right, np.array([[0.5, 0.1]]))[0, 1] == -c.w_max
    assert s(free_right, np.array([[0.5, 1.0]]))[0, 1] == 1.0  # already turning: kept


def test_blind_full_speed_never_collides():
    # A robot that always asks for full speed ahead and a slight turn, in a cluttered
    # room: without the stop it hits a wall within seconds, with it it never does.
    g = np.zeros((40, 40), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    rng = np.random.default_rng(0)
    for r, c in rng.integers(4, 36, (25, 2)):
        g[r:r + 2, c:c + 2] = 1
    g[2:5, 2:5] = 0
    world = World(g, 0.5, (0.0, 0.0), (1.75, 1.75, 0.3), name="clutter")
    cfg = SimConfig(crop_size=0, max_steps=600)
    for filtered, expect_collision in ((False, True), (True, False)):
        sim = BatchSim([world], cfg, num_envs=4, seed=1, autoreset=False)
        obs = sim.reset()
        stop = SafetyStop(cfg)
        hit = False
        for _ in range(600):
            a = np.tile([[0.6, 0.2]], (4, 1))
            obs, _, term, _, info = sim.step(stop(obs["lidar"], a) if filtered else a)
            if term.any():
                hit = True
                break
            if info["done"].all():
                break
        assert hit == expect_collision
