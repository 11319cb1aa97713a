"""One step of BatchSim: motion and collision, reward, mapping, episode ends,
observations, against hand-computed values and the slow references."""

import math

import numpy as np
import pytest

from tests.sim.reference import ray_cells, ray_hit, visible_cells
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.config import SimConfig
from toolkit.sim.constants import DISCRETE_ACTIONS, MAP_FREE, MAP_OCCUPIED, MAP_UNKNOWN
from toolkit.worldgen.world import World


def open_world(rows=10, cols=10, start=(4.0, 2.5, 0.0), walls=()):
    g = np.zeros((rows, cols), np.uint8)
    for r, c in walls:
        g[r, c] = 1
    return World(g, 0.5, (0.0, 0.0), start, name="open")


def test_collision_at_the_grid_edge_by_hand():
    # 5 m x 5 m, no walls: the edge x = 5 is the obstacle. Robot at x = 4.0 heading +x
    # at 0.6 m/s moves 0.3 m per step in 3 sub-steps of 0.1 m (longest 0.125 m).
    # Step 1: x = 4.3; step 2: x = 4.6 (disc edge 4.95 < 5); step 3: the first sub-step
    # to 4.7 puts the disc edge at 5.05: collision, pose stays at 4.6.
    sim = BatchSim([open_world()], SimConfig(crop_size=0), num_envs=1)
    sim.reset()
    a = np.array([[0.6, 0.0]])
    for expected_x in (4.3, 4.6):
        _, r, term, trunc, info = sim.step(a)
        assert not term[0] and not trunc[0]
        assert sim.pose[0, 0] == pytest.approx(expected_x)
    _, r, term, trunc, info = sim.step(a)
    assert term[0] and not trunc[0] and info["done"][0]
    assert r[0] == -200.0
    ep = dict(zip(EPISODE_FIELDS, info["episode"][0]))
    assert ep["collisions"] == 1.0 and ep["duration_s"] == 1.5
    assert ep["path_m"] == pytest.approx(0.6)  # 0.3 + 0.3, nothing of the failed sub-step
    # auto-reset: back at the start
    assert sim.pose[0].tolist() == [4.0, 2.5, 0.0]


def test_reward_is_new_area_over_dt_and_cells_match_the_camera_reference():
    walls = [(r, 6) for r in range(2, 9)]
    world = open_world(12, 12, (1.75, 3.25, 0.3), walls)
    cfg = SimConfig(crop_size=0)
    sim = BatchSim([world], cfg, num_envs=1)
    sim.reset()
    grid = world.grid
    rc = cfg.camera_range / world.resolution
    expected = visible_cells(grid, 1.75 / 0.5, 3.25 / 0.5, 0.3, rc, cfg.camera_fov)
    assert set(zip(*np.nonzero(sim.layer(0, "searched")))) == expected
    for v, w in [(0.0, 1.25), (0.4, -1.0), (0.3, 0.5)]:
        before = int(sim.layer(0, "searched").sum())
        _, r, term, _, _ = sim.step(np.array([[v, w]]))
        assert not term[0]
        x, y, yaw = sim.pose[0]
        expected |= visible_cells(grid, x / 0.5, y / 0.5, yaw, rc, cfg.camera_fov)
        after = sim.layer(0, "searched")
        assert set(zip(*np.nonzero(after))) == expected
        assert r[0] == pytest.approx((after.sum() - before) * 0.25 / 0.5)
    assert sim.searched_cells[0] == len(expected)


def test_map_codes_after_the_first_scan_match_reference():
    walls = [(5, c) for c in range(2, 9)] + [(2, 2)]
    world = open_world(10, 12, (2.25, 1.25, 0.0), walls)
    cfg = SimConfig(crop_size=0, lidar_beams=24)
    sim = BatchSim([world], cfg, num_envs=1)
    obs = sim.reset()
    grid = world.grid
    px, py = 2.25 / 0.5, 1.25 / 0.5
    expected = np.zeros(grid.shape, np.uint8)
    for b in range(24):
        a = 2 * math.pi * b / 24
        dx, dy = math.cos(a), math.sin(a)
        d, cell = ray_hit(grid, px, py, dx, dy, 200.0)
        assert obs["lidar"][0, b] == pytest.approx(d * 0.5 / 100.0, abs=1e-6)
        for rc in ray_cells(grid, px, py, dx, dy, d):
            if not grid[rc]:
                expected[rc] = MAP_FREE
        if cell is not None:
            expected[cell] = MAP_OCCUPIED
    assert np.array_equal(sim.layer(0, "map"), expected)
    assert (expected == MAP_UNKNOWN).any() and (expected == MAP_OCCUPIED).any()


def test_truncation_is_separate_from_termination():
    sim = BatchSim([open_world()], SimConfig(crop_size=0, max_steps=3), num_envs=1)
    sim.reset()
    spin = np.array([[0.0, 1.0]])
    for _ in range(2):
        _, _, term, trunc, _ = sim.step(spin)
        assert not term[0] and not trunc[0]
    _, _, term, trunc, info = sim.step(spin)
    assert trunc[0] and not term[0]
    ep = dict(zip(EPISODE_FIELDS, info["episode"][0]))
    assert ep["duration_s"] == 1.5 and ep["collisions"] == 0.0 and ep["path_m"] == 0.0
    assert ep["search_speed"] == pytest.approx(ep["searched_m2"] / 1.5)
    assert ep["coverage"] == pytest.approx(ep["searched_m2"] / 25.0)
    assert sim.t[0] == 0  # reset


def test_discrete_actions_use_roblearns_table():
    cfg = SimConfig(crop_size=0, discrete_actions=True)
    sim = BatchSim([open_world(20, 20, (5.0, 5.0, 0.0))], cfg, num_envs=7, world_ids=np.zeros(7, int))
    sim.reset()
    _, _, _, _, _ = sim.step(np.arange(7))
    for i, (v, w) in enumerate(DISCRETE_ACTIONS):
        # exact unicycle arc over 0.5 s
        th = w * 0.5
        x = 5.0 + (v / w * math.sin(th) if w else v * 0.5)
        y = 5.0 - (v / w * (math.cos(th) - 1) if w else 0.0)
        assert sim.pose[i, :2] == pytest.approx([x, y], abs=1e-9)
        assert sim.obs["last_action"][i].tolist() == pytest.approx([v / 0.6, w / 1.25])


def test_map_crop_is_egocentric():
    # Wall cell (4, 9) straight ahead (+x) of a robot at (2.25, 2.25) heading 0. After a
    # scan along the heading it is known-occupied; in the crop "ahead" is row 0 side.
    world = open_world(10, 12, (2.25, 2.25, 0.0), [(4, 9)])
    cfg = SimConfig(crop_size=16, crop_resolution=0.5, lidar_beams=4)
    sim = BatchSim([world], cfg, num_envs=1)
    obs = sim.reset()
    crop = obs["map"][0, 0]
    # Crop cell (a, b) samples forward (7.5 - a) * 0.5 m, left (7.5 - b) * 0.5 m. The
    # wall spans x in [4.5, 5) = forward [2.25, 2.75): a = 3; y in [2, 2.5) = left
    # [-0.25, 0.25): b = 8.
    assert crop[3, 8] == 1.0
    # Between robot and wall the beam crossed free cells (a = 4..7); behind the robot
    # beam 2 (-x) crossed free cells to the grid edge (a = 8..12, x = 0.0 at a = 12);
    # a = 13 samples x = -0.25, outside the grid, which reads as occupied.
    assert (crop[4:13, 8] == 0.5).all() and crop[13, 8] == 1.0
    assert np.array_equal(crop, slow_crop(sim.layer(0, "map"), sim.pose[0], 16, 0.5, 0.5))
    # Turn the robot to face +y: the same wall is now to its right (large b). (A hair
    # past pi / 2, so that no sample falls exactly on a cell edge.)
    sim.pose[0, 2] = math.pi / 2 + 1e-3
    obs = sim.observe()
    # Facing +y, the wall 2.25..2.75 m along +x is on the robot's right: left -2.5 m
    # -> b = 12 or 13; and 0 m ahead (y 2.0..2.5 vs robot 2.25): a = 7 or 8.
    assert [a for a, b in np.argwhere(obs["map"][0, 0] == 1.0) if b in (12, 13)] != []
    assert np.array_equal(obs["map"][0, 0], slow_crop(sim.layer(0, "map"), sim.pose[0], 16, 0.5, 0.5))


def slow_crop(codes, pose, size, cell, res):
    """Crop by the definition: sample (forward, left) offsets in the robot frame."""
    value = {0: 0.0, 1: 0.5, 2: 1.0}
    x0, y0, yaw = pose
    out = np.zeros((size, size), np.float32)
    for a in range(size):
        for b in range(size):
            fwd, left = (size / 2 - 0.5 - a) * cell, (size / 2 - 0.5 - b) * cell
            x = x0 + fwd * math.cos(yaw) - left * math.sin(yaw)
            y = y0 + fwd * math.sin(yaw) + left * math.cos(yaw)
            r, c = math.floor(y / res), math.floor(x / res)
            inside = 0 <= r < codes.shape[0] and 0 <= c < codes.shape[1]
            out[a, b] = value[int(codes[r, c])] if inside else 1.0
    return out


def test_final_scan_after_a_collision_matches_the_final_pose():
    # Regression: the scan used to stay at the previous step's pose while the heading
    # moved on, so a replay drew rays through walls.
    world = open_world(12, 12, (3.0, 3.0, 0.0), [(r, 9) for r in range(12)])
    cfg = SimConfig(crop_size=0, lidar_beams=8)
    sim = BatchSim([world], cfg, num_envs=1, autoreset=False)
    sim.reset()
    for _ in range(40):  # an arc of radius 3 m runs into the wall at x = 4.5 m
        obs, r, term, _, _ = sim.step(np.array([[0.6, 0.2]]))
        if term[0]:
            break
    assert term[0] and sim.pose[0, 2] != 0.0
    x, y, yaw = sim.pose[0]
    for b in range(8):
        a = yaw + 2 * math.pi * b / 8
        d, _ = ray_hit(world.grid, x / 0.5, y / 0.5, math.cos(a), math.sin(a), 200.0)
        assert obs["lidar"][0, b] == pytest.approx(d * 0.5 / 100.0, abs=1e-6)


def test_a_reset_leaves_the_planes_of_a_fresh_sim():
    # Episodes alternate between a large world and a small one. A reset clears only the
    # tiles the sensors touched; after each, the env's planes (every word, also those
    # past the small world's tiles) must equal a fresh sim's after its first scan from
    # the same start: nothing of the last episode is left.
    rng = np.random.default_rng(3)
    pillars = [tuple(rc) for rc in np.argwhere(rng.random((60, 90)) < 0.02)]
    big, small = open_world(60, 90, (5.0, 5.0, 0.0), pillars), open_world(20, 26, (3.0, 3.0, 0.0))
    # Two beams (ahead, behind): the camera's cone reaches past the rays' cells.
    cfg = SimConfig(max_steps=25, lidar_beams=2, crop_size=0, random_start=True)

    def other_world(ids, sim):
        sim.next_world[ids] = 1 - sim.world[ids]

    sim = BatchSim([big, small], cfg, num_envs=3, seed=1, world_ids=[0, 1, 0], reset_hook=other_world)
    sim.reset()
    switches = set()
    for _ in range(120):
        before = sim.world.copy()
        a = np.stack([rng.uniform(0.2, 0.6, 3), rng.uniform(-1.0, 1.0, 3)], 1)
        _, _, _, _, info = sim.step(a)
        for i in np.flatnonzero(info["done"]):
            fresh = BatchSim([big, small], cfg, num_envs=1, world_ids=[sim.world[i]])
            fresh.next_start[0] = sim.pose[i]
            fresh.reset()
            for name in ("known", "occupied", "searched"):
                assert np.array_equal(getattr(sim, name)[i], getattr(fresh, name)[0]), name
            switches.add((int(before[i]), int(sim.world[i])))
    assert switches == {(0, 1), (1, 0)}
