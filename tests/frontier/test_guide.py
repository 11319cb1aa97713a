"""``FrontierGuide``: the guide's values against a slow reference from its planner's
path, by hand in a corridor, no goal in a searched closet, replanning off the path,
the clearance its path keeps, and bad settings."""

import math

import numpy as np
import pytest

from tests.frontier.maps import world_from_rows
from tests.frontier.test_policy import CLOSET, ROOMS
from toolkit.errors import AutosearchError
from toolkit.frontier.guide import DIM, FrontierGuide, GuideConfig, saved_guide
from toolkit.settings import from_mapping
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.sim.constants import MAP_OCCUPIED
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

# A corridor 3 cells wide (rows 1..3) and 38 long; the robot at its west end, on row 2.
CORRIDOR = [
    "########################################",
    "#......................................#",
    "#......................................#",
    "#......................................#",
    "########################################"]


def corridor(yaw):
    return world_from_rows(CORRIDOR, (1.25, 1.25, yaw), name="corridor")


def guide_of(worlds, config=None, envs=None, **sim):
    sim = BatchSim(worlds, SimConfig(crop_size=0, **sim), num_envs=envs or len(worlds), world_ids=range(len(worlds)))
    obs = sim.reset()
    guide = FrontierGuide(sim, config or GuideConfig(method="camera-frontier"))
    guide.begin_episodes(np.arange(sim.num_envs))
    return sim, obs, guide


def reference(sim, guide):
    """The module doc's values, env by env, from the planner's path in plain Python."""
    st, cfg = guide.planner.state, guide.config
    out = np.zeros((sim.num_envs, DIM))
    for i in range(sim.num_envs):
        if st.exhausted[i] or st.waypoint[i] < 0 or st.path_len[i] == 0:
            continue
        w = sim.world[i]
        cols, res = int(sim.store.cols[w]), float(sim.store.res[w])
        ox, oy = sim.store.origin[w]
        ahead = max(round(cfg.lookahead / res), 1)
        j = min(int(st.path_pos[i]) + ahead, int(st.path_len[i]) - 1)
        cell = int(st.path[i, j])
        tx, ty = ox + (cell % cols + 0.5) * res, oy + (cell // cols + 0.5) * res
        x, y, yaw = sim.pose[i]
        d = math.hypot(tx - x, ty - y) + (int(st.path_len[i]) - 1 - j) * res
        b = math.atan2(ty - y, tx - x) - yaw
        out[i] = [math.cos(b), math.sin(b), d / (d + cfg.distance_scale), 1.0]
    return out


def test_the_bearing_points_down_the_corridor_in_the_robots_frame():
    # Facing east (yaw 0) the unsearched corridor lies ahead: bearing ~ 0. Facing north
    # (yaw pi/2) it lies to the right: bearing ~ -pi/2. The path keeps within the
    # corridor's rows, at most 0.5 m off the robot's, and its point 8 cells on (4 m
    # ahead) lies at least 6 cells (3 m) east (two steps at most are diagonal, to another
    # row), so the bearing is within atan(0.5 / 3) = 0.165 rad of the corridor's axis.
    sim, obs, guide = guide_of([corridor(0.0), corridor(math.pi / 2)],
                               GuideConfig(method="camera-frontier", lookahead=4.0))
    g = guide.observe(sim)
    assert g.dtype == np.float32 and g.shape == (2, DIM)
    tol = math.atan(0.5 / 3)
    assert g[0, 0] >= math.cos(tol) - 1e-6 and abs(g[0, 1]) <= math.sin(tol) + 1e-6
    assert abs(g[1, 0]) <= math.sin(tol) + 1e-6 and g[1, 1] <= -math.cos(tol) + 1e-6
    assert (g[:, 3] == 1).all() and (0 < g[:, 2]).all() and (g[:, 2] < 1).all()
    assert np.allclose(g, reference(sim, guide), atol=1e-6)


def test_values_follow_the_reference_through_an_episode():
    # The robot drives a fixed arc through the rooms; the guide replans as it strays.
    sim, obs, guide = guide_of([ROOMS, ROOMS], envs=2, max_steps=200)
    actions = np.array([[0.3, 0.2], [0.4, -0.3]])
    valid = 0
    for _ in range(60):
        g = guide.observe(sim)
        assert np.allclose(g, reference(sim, guide), atol=1e-5)
        assert np.allclose(g[:, 0] ** 2 + g[:, 1] ** 2, g[:, 3], atol=1e-5)  # a unit vector, or none
        valid += int(g[:, 3].sum())
        obs, _, term, _, _ = sim.step(actions)
        if term.any():
            break
    assert valid > 0


def test_the_guide_replans_when_the_robot_leaves_its_path():
    sim, obs, guide = guide_of([ROOMS])
    guide.observe(sim)
    before = int(guide.planner.decisions[0])
    guide.observe(sim)
    assert guide.planner.decisions[0] == before  # on its path, within the replan interval
    sim.pose[0, :2] += (4.0, 0.5)  # teleported 4 m east, still in the hall
    guide.observe(sim)
    assert guide.planner.decisions[0] == before + 1


def test_no_goal_in_a_searched_closet():
    # The closet's every cell is searched after some turning: the planner runs out of
    # goals and the guide gives zeros, retrying every replan_interval steps.
    sim, obs, guide = guide_of([CLOSET], GuideConfig(method="camera-frontier", replan_interval=4), max_steps=200)
    spin = np.array([[0.0, 1.0]])
    for _ in range(40):
        g = guide.observe(sim)
        obs, *_ = sim.step(spin)
    assert guide.planner.exhausted[0] or guide.planner.state.waypoint[0] < 0
    assert (g == 0).all()


@pytest.mark.parametrize("field, value", [("method", "oracle-camera-frontier"), ("alpha", 1.5),
                                          ("replan_interval", 0), ("lookahead", 0.0), ("off_path", -1.0),
                                          ("plan_resolution", 0.0), ("clearance", -0.1)])
def test_bad_settings_raise_the_project_error(field, value):
    with pytest.raises(AutosearchError, match="guide"):
        GuideConfig(**{"method": "camera-frontier", field: value})


def test_the_off_guide_has_no_values():
    assert GuideConfig().dim == 0 and not GuideConfig().enabled
    assert GuideConfig(method="map-frontier").dim == DIM


def l_corridor() -> World:
    """A 2 m corridor at 0.1 m cells running east 5 m, then north 5 m (an inner corner
    at (3.5, 2.5)); the robot at its west end facing east."""
    g = np.ones((60, 60), np.uint8)
    g[5:25, 5:55] = 0   # y 0.5..2.5, x 0.5..5.5
    g[5:55, 35:55] = 0  # x 3.5..5.5, y 0.5..5.5
    return World(g, 0.1, (0.0, 0.0), (1.0, 1.5, 0.0), name="l-corridor")


def path_clearance(sim, guide) -> float:
    """Least distance from a centre of the guide's path, beyond the robot's own cell, to
    a cell its map knows occupied (an axis-aligned square), m: brute force."""
    st, res = guide.planner.state, float(sim.store.res[0])
    occ = np.argwhere(sim.layer(0, "map") == MAP_OCCUPIED)
    least = math.inf
    for cell in st.path[0, 1: st.path_len[0]]:
        r, c = divmod(int(cell), int(sim.store.cols[0]))
        dx = np.maximum(np.abs(occ[:, 1] - c) * res - res / 2, 0)
        dy = np.maximum(np.abs(occ[:, 0] - r) * res - res / 2, 0)
        least = min(least, float(np.hypot(dx, dy).min()))
    return least


@pytest.mark.parametrize("clearance", [0.02, 0.3])
def test_the_path_keeps_the_guide_s_clearance(clearance):
    # The unsearched corridor north lies round the inner corner: no path cell may lie
    # within radius + clearance (0.37 or 0.65 m) of a known wall; the shortest way
    # round the corner, at the planners' 0.02, passes nearer than 0.65 (the inflation
    # cost alone does not keep it off the corner: measured 0.45 m), which on real maps
    # runs inside the safety stop's 0.1 m margin.
    sim, obs, guide = guide_of([l_corridor()], GuideConfig(method="camera-frontier", clearance=clearance),
                               lidar_beams=360)
    for _ in range(11):  # a full turn on the spot: the eastern leg is searched, the walls mapped
        guide.observe(sim)
        sim.step(np.array([[0.0, 1.25]]))
    guide.observe(sim)
    assert guide.planner.config.clearance == clearance
    st = guide.planner.state
    goal_row = int(st.path[0, st.path_len[0] - 1]) // 60
    assert goal_row > 25  # the goal lies up the northern leg: the path turns the corner
    least = path_clearance(sim, guide)
    assert least >= 0.35 + clearance - 1e-9
    if clearance == 0.02:
        assert least < 0.65


def test_guides_saved_before_the_clearance_existed_had_the_planners():
    old = {"method": "camera-frontier", "alpha": 0.5, "lookahead": 1.0}
    assert from_mapping(GuideConfig, saved_guide(old)).clearance == 0.02
    assert GuideConfig(method="camera-frontier").clearance == 0.3  # new ones
    assert saved_guide({**old, "clearance": 0.3})["clearance"] == 0.3 and saved_guide(None) == {}


def test_a_goal_the_robot_circles_within_reach_is_given_up(shared_dir):
    """On turtlebot3_world from this start (the real-map table's episode 71), the goal
    is a cell some 0.1 m off that the camera never searches: the follower circled it for
    the whole episode (12.3 m², coverage 0.62). Given up after ``CIRCLED_S`` within reach,
    the robot goes on and searches the map (19.5 m², out of 19.8)."""
    from toolkit.frontier.follower import GuideFollower
    from toolkit.worldgen.importers import import_world

    world = import_world(shared_dir / "maps" / "turtlebot3_world" / "map.yaml",
                         start=(1.725, -0.725, -1.6767))
    sim = BatchSim(WorldBank([world]), SimConfig(max_steps=1000), num_envs=1, seed=0)
    obs = sim.reset()
    follower = GuideFollower(sim, GuideConfig(method="camera-frontier", alpha=0.5))
    follower.begin_episodes(np.arange(1), np.zeros(1, np.uint64))
    gave_up = 0
    for _ in range(300):
        before = int(follower.guide.planner.state.n_black[0])
        obs, *_ = sim.step(follower.act(obs, sim))
        gave_up += int(follower.guide.planner.state.n_black[0]) > before
    res = float(sim.store.res[0])
    assert gave_up >= 1
    assert sim.searched_cells[0] * res * res > 18.0  # the whole map, not the 12.3 m² of the circling
