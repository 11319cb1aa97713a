"""Planner bugs found in evaluation runs, each pinned by a test."""

import math

import numpy as np
import pytest

from tests.frontier.maps import F, O, U, clear_of, map_view, robot_planes, set_bits
from tests.frontier.test_policy import begin
from toolkit.frontier.constants import CAMERA, ROBOT_MAP
from toolkit.frontier.control import follow, safe_speed, segment_safe
from toolkit.frontier.costmap import point_clear
from toolkit.frontier.policy import FrontierPolicy
from toolkit.frontier.state import Params
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.bits import pack_plane, unpack_plane
from toolkit.sim.config import SimConfig
from toolkit.sim.geometry import disc_collides
from toolkit.sim.motion import move
from toolkit.worldgen.world import World

def follow_on(codes, res, pose, path_cells, lookahead=1.0):
    """``follow`` on a fully known robot map (codes, row 0 first) for a robot at
    ``pose`` (x, y, yaw in metres) along ``path_cells`` [(r, c), ...]; returns (v, w)
    and the robot map's planes."""
    codes = np.asarray(codes, np.uint8)
    rows, cols = codes.shape
    known, occ = robot_planes(codes)
    searched = np.zeros_like(known)
    clear = clear_of(codes == O, 0.5 / res)  # the follower needs no farther
    path = np.array([r * cols + c for r, c in path_cells], np.int64)
    p = Params(method=CAMERA, mode=ROBOT_MAP, replan=10.0, reach=0.5, lookahead=float(lookahead), turn=0.6, v_max=0.6,
               w_max=1.25, dt=0.5, deadline_speed=0.5, deadline_slack=20.0, radius=0.35, substep=0.25, margin=0.01,
               recovery=True)
    v, w, _ = follow(map_view(known, occ, searched, clear, rows, cols, res=res), p, pose[0], pose[1], pose[2], path,
                     len(path), 0)
    return v, w


def collides(codes, res, pose, v, w):
    """Does the simulator's motion at (v, w) from ``pose`` hit a wall of ``codes``?"""
    grid = (np.asarray(codes) == O).astype(np.uint8)
    p = np.array([list(pose)], np.float64)
    hit, _ = move(p, 0, v, w, 0.5, 0.25 * res, pack_plane(grid), 0, grid.shape[0], grid.shape[1], res, 0.0, 0.0, 0.35)
    return hit


def test_path_following_keeps_clear_of_a_wall_corner():
    # Regression (tunnel_circuit_practice_01, map frontier): the straight line to the
    # lookahead point cut a wall corner. 0.5 m cells, a wall block rows 0..4, cols 0..4
    # (its corner at (2.5 m, 2.5 m)), the robot at (3.3, 2.6) m. The segment to the
    # centre of (7, 3), (1.75, 3.75) m, passes the corner 0.557 m away (closest at
    # t = 0.302): safe; the one to (5, 4), (2.25, 2.75) m, crosses x = 2.5 m at
    # y = 2.714 m, 0.214 m above the block: not. Safe means 0.35 + 0.01 m clear.
    codes = np.full((12, 12), F, np.uint8)
    codes[0:5, 0:5] = O
    known, occ = robot_planes(codes)
    clear = clear_of(codes == O, 2.0)
    searched = np.zeros_like(known)
    m = map_view(known, occ, searched, clear, 12, 12)
    assert segment_safe(m, 3.3, 2.6, 1.75, 3.75, 0.36)
    assert not segment_safe(m, 3.3, 2.6, 2.25, 2.75, 0.36)
    # Following the path up and round the block (lookahead 2 m): (7, 3) is the farthest
    # point within 2 m ((7, 2) is 2.35 m away), 0.93 rad off a robot facing +y: turn.
    path = [(5, 6), (6, 6), (7, 6), (7, 5), (7, 4), (7, 3), (7, 2)]
    v, w = follow_on(codes, 0.5, (3.3, 2.6, math.pi / 2), path, lookahead=2.0)
    err = math.atan2(1.15, -1.55) - math.pi / 2
    assert v == 0.0 and w == pytest.approx(min(err / 0.5, 1.25))


def test_follower_does_not_overshoot_a_near_target_into_a_wall():
    # Regression (nav2_depot at 0.05 m, camera frontier: 2 collisions in 16 episodes):
    # when the follower could aim only at the next path point, 6 cm ahead (the farther
    # ones were not safe to aim at), the robot drove v_max cos(error), 0.3 m in a step,
    # past it into the wall beyond; the speed was capped only by the path's end. 0.05 m
    # cells, a wall along row 30 (y >= 1.5 m), the robot at (1.025, 1.025) m facing it;
    # the path goes one cell north, then east. A 6 cm lookahead leaves only the next
    # point, (21, 20), centre (1.025, 1.075) m, 5 cm ahead.
    codes = np.full((40, 60), F, np.uint8)
    codes[30, :] = O
    pose = (1.025, 1.025, math.pi / 2)
    path = [(20, 20), (21, 20)] + [(21, c) for c in range(21, 45)]
    v, w = follow_on(codes, 0.05, pose, path, lookahead=0.06)
    assert v == pytest.approx(0.05 / 0.5) and w == pytest.approx(0.0)  # the 5 cm in one step
    assert not collides(codes, 0.05, pose, v, w)
    assert collides(codes, 0.05, pose, 0.6, 0.0)  # the old speed: 0.3 m north, 0.175 m from the wall


@pytest.mark.parametrize("res", [0.05, 0.1, 0.5])
def test_no_step_of_the_follower_hits_a_known_wall(res):
    # Whatever the path asks, the step the follower returns never hits a wall the robot
    # knows (here the robot map is the ground truth): random walls, random collision-
    # free poses, random paths.
    rng = np.random.default_rng(int(res * 100))
    rows = cols = int(round(6.0 / res))  # 6 m x 6 m
    for case in range(40):
        codes = np.full((rows, cols), F, np.uint8)
        for _ in range(8):  # boxes of 0.1..1 m
            x0, y0 = rng.uniform(0, 6, 2)
            w_, h_ = rng.uniform(0.1, 1.0, 2)
            codes[int(y0 / res):int((y0 + h_) / res) + 1, int(x0 / res):int((x0 + w_) / res) + 1] = O
        walls = pack_plane(codes == O)
        while True:
            x, y = rng.uniform(0.4, 5.6, 2)
            if not disc_collides(walls, 0, rows, cols, x / res, y / res, 0.35 / res):
                break
        r, c = int(y / res), int(x / res)
        path = [(r, c)]
        for _ in range(int(2.0 / res)):  # a random walk of 2 m or more
            dr, dc = rng.integers(-1, 2, 2)
            path.append((min(max(path[-1][0] + dr, 0), rows - 1), min(max(path[-1][1] + dc, 0), cols - 1)))
        pose = (x, y, rng.uniform(-math.pi, math.pi))
        v, w = follow_on(codes, res, pose, path)
        assert not collides(codes, res, pose, v, w), case


def test_follower_keeps_clear_of_unknown_cells_beside_known_walls():
    # Regression (nav2_depot at 0.05 m, map frontier): a box's corner cell was unknown
    # (no LiDAR beam had hit it) beside a known one; the path kept 0.37 m from the known
    # cells and the robot clipped the unknown corner. 0.05 m cells: a wall along row 20
    # (y 1.0..1.05 m) for x < 1.5 m, its end (20, 30) (x 1.5..1.55 m) unknown. The
    # robot at x = 1.87 m clears the known end by 0.37 m, the unknown one by 0.32 m, and
    # drives north past it along the path (col 37, x = 1.875 m).
    codes = np.full((40, 60), F, np.uint8)
    codes[20, :30] = O
    codes[20, 30] = U
    pose = (1.87, 0.75, math.pi / 2)
    path = [(r, 37) for r in range(15, 36)]
    v, w = follow_on(codes, 0.05, pose, path)
    truth = codes.copy()
    truth[20, 30] = O  # it was the wall's end: 0.3 m north it would have hit it
    assert collides(truth, 0.05, pose, 0.6, w) and not collides(truth, 0.05, pose, v, w)
    # halved twice: 0.15 m north it would pass 0.335 m from the corner, 0.075 m north
    # it keeps 0.365 m
    assert v == pytest.approx(0.15, abs=1e-3)
    codes[20, 30] = F  # known free instead: nothing to fear, full speed
    v2, _ = follow_on(codes, 0.05, pose, path)
    assert v2 == pytest.approx(0.6, abs=1e-3)


def room_world(res, door_m, start=(0.8, 0.8, 0.0)):
    """A 2 x 2 m room (x 0.2..2.2 m) whose only way out is a door of ``door_m`` in its
    east wall (x 2.2..2.4 m), into a 6 x 4 m hall (x 2.4..8.4 m): the rest of the
    world is behind the door."""
    n_x, n_y = int(round(8.6 / res)), int(round(4.4 / res))
    g = np.ones((n_y, n_x), np.uint8)

    def free(x0, x1, y0, y1):
        g[int(round(y0 / res)):int(round(y1 / res)), int(round(x0 / res)):int(round(x1 / res))] = 0

    free(0.2, 2.2, 0.2, 2.2)
    free(2.4, 8.4, 0.2, 4.2)
    mid = 1.25  # door edges on cell edges at 0.05, 0.1 and 0.5 m
    free(2.2, 2.4, mid - door_m / 2, mid + door_m / 2)
    return World(g, res, (0.0, 0.0), start, name=f"door{res}")


@pytest.mark.parametrize("res, door_m", [(0.05, 0.8), (0.1, 0.9), (0.5, 1.5)])
@pytest.mark.parametrize("method", ["camera-frontier", "map-frontier"])
def test_the_robot_goes_through_a_narrow_door_to_the_rest(res, door_m, method):
    # Regression (real maps at 0.05-0.1 m): traversable space kept 0.45 m from walls, so
    # doors under 0.9 m (plus rounding) were closed, the planners saw only the first
    # room and gave up. Doors of the robot (0.7 m) plus clearance stay open: the robot
    # leaves the room, searches the hall and never collides.
    world = room_world(res, door_m)
    steps = 200
    sim = BatchSim([world], SimConfig(crop_size=0, max_steps=steps), num_envs=1, autoreset=False)
    obs = sim.reset()
    pol = FrontierPolicy(sim, method, (0.5, 0.5))
    begin(pol)
    hall = 0
    for _ in range(steps):
        obs, _, term, _, info = sim.step(pol.act(obs, sim).copy())
        assert not term[0]
        hall = max(hall, sim.pose[0, 0] > 2.6)
    searched = sim.layer(0, "searched")
    x = (np.arange(world.shape[1]) + 0.5) * res
    hall_cells = (world.grid == 0) & (x[None, :] > 2.4)
    assert hall and searched[hall_cells].mean() > 0.5


def test_a_robot_that_starts_in_a_lethal_cell_leaves_it():
    # Regression: a start within the lethal distance of a wall (random starts at fine
    # resolutions put the robot anywhere its disc fits) was not traversable, the path
    # began with a step into untraversable cells, and the path check replanned every
    # step while the robot stood still. 0.05 m cells; the robot 0.36 m from the wall.
    world = room_world(0.05, 0.8)
    sim = BatchSim([world], SimConfig(crop_size=0, max_steps=40), num_envs=1, autoreset=False)
    sim.next_start[0] = (0.56, 1.25, 0.0)  # 0.36 m from the room's west wall (x = 0.2 m)
    obs = sim.reset()
    pol = FrontierPolicy(sim, "camera-frontier", (0.5, 0.5))
    begin(pol)
    for _ in range(20):
        obs, _, term, _, _ = sim.step(pol.act(obs, sim).copy())
        assert not term[0]
    assert pol.decisions[0] <= 4  # not a replan per step
    assert sim.pose[0, 0] - 0.2 > 0.37  # out of the lethal band along the west wall


@pytest.mark.parametrize("method", ["camera-frontier", "map-frontier", "oracle-camera-frontier"])
def test_no_collision_on_a_fine_urban_floor_plan(method):
    # Regression (floor plans at 0.05-0.1 m: camera and map frontiers collided in 7 and
    # 4 of 16 episodes): 3 random starts on a 40 m urban world at 0.1 m, 120 steps.
    from toolkit.worldgen.urban import UrbanGenerator

    world = UrbanGenerator.from_difficulty(0.8, 40.0, 0.1).generate(2, name="u")
    sim = BatchSim([world], SimConfig(crop_size=0, max_steps=120, random_start=True), num_envs=3, seed=3,
                   autoreset=False)
    obs = sim.reset()
    pol = FrontierPolicy(sim, method, (0.5, 0.5))
    begin(pol, np.arange(3))
    for _ in range(120):
        obs, _, term, _, info = sim.step(pol.act(obs, sim).copy())
        assert not term.any()
    assert (info["episode"][:, EPISODE_FIELDS.index("searched_m2")] > 20).all()


def test_map_frontier_is_exhausted_only_with_no_map_frontier_left():
    # nav2_depot at 0.5 m: map frontier exhausted at coverage 0.60 (camera frontier 0.93).
    # Not an early stop: at 0.5 m cells the 100 m LiDAR maps the depot in about 200
    # steps, and no traversable cell the robot can reach then has an unknown
    # 4-neighbour (the paper's MFE stops when its map is complete). Pinned on the L
    # world: at the exhausting step, check that by hand on the robot's map (lethal:
    # within 0.37 m of a known-occupied square or the grid's edge).
    from scipy import ndimage

    from tests.frontier.test_policy import L_WORLD

    sim = BatchSim([L_WORLD], SimConfig(crop_size=0, max_steps=300), num_envs=1)
    obs = sim.reset()
    pol = FrontierPolicy(sim, "map-frontier", (0.5, 0.5))
    begin(pol)
    for _ in range(300):
        a = pol.act(obs, sim)
        if pol.exhausted[0]:
            break
        obs, *_ = sim.step(a)
    assert pol.exhausted[0]
    m = sim.layer(0, "map")
    rows, cols = m.shape
    occ = np.pad(m == O, 1, constant_values=True)
    lethal = np.zeros_like(m, bool)
    for dr in range(-1, 2):  # at 0.5 m the squares within 0.37 m: the 3 x 3
        for dc in range(-1, 2):
            lethal |= occ[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
    trav = (m == F) & ~lethal
    labels, _ = ndimage.label(trav)
    r, c = L_WORLD.cell_of(*sim.pose[0, :2])
    region = labels == labels[r, c]
    assert labels[r, c] > 0 and np.count_nonzero(region) > 50
    unknown_side = ndimage.binary_dilation(m == U, structure=ndimage.generate_binary_structure(2, 1))
    assert not (region & unknown_side).any()
    # ... while the camera has left cells unsearched: MFE's known weakness
    assert sim.layer(0, "searched").sum() < np.count_nonzero(L_WORLD.reachable_free)


def test_the_follower_aims_through_the_middle_of_a_doorway_it_only_just_fits():
    # A 0.72 m doorway in a 2 cm wall at 0.02 m cells (36 cells: the middle is a cell
    # edge, every cell centre 0.35 m or nearer from a jamb). A robot at the doorway's
    # mouth, 1 cm off the middle: no segment keeps the margin, so the follower takes the
    # narrow way (disc alone), aims at the middle (within a cell) and slows down.
    from toolkit.frontier.control import NARROW_SPEED, centred

    res = 0.02
    rows, cols = 101, 101
    codes = np.full((rows, cols), F, np.uint8)
    codes[:, 50] = O
    lo = (rows - 36) // 2
    codes[lo:lo + 36, 50] = F
    middle_y = (lo + 18) * res
    pose = (50 * res - 0.05, middle_y + 0.01, 0.0)
    r0 = int(pose[1] / res)
    path = [(r0, c) for c in range(int(pose[0] / res), 60)]
    v, w = follow_on(codes, res, pose, path)
    assert 0.0 < v <= NARROW_SPEED * 0.6 + 1e-12
    assert w < 0  # towards the middle, below the robot
    known, occ = robot_planes(codes)
    m = map_view(known, occ, np.zeros_like(known), clear_of(codes == O, 0.5 / res), rows, cols, res=res)
    tx, ty = centred(m, pose[0], pose[1], (52 + 0.5) * res, (r0 + 0.5) * res, 0.37)
    assert abs(ty - middle_y) <= res / 4 + 1e-9


def _open_room(unseen_from_row, res=0.1, size=30):
    """A size x size room at ``res`` m, seen and free, but unseen from row
    ``unseen_from_row`` up (no obstacle anywhere: only the grid's edge)."""
    codes = np.full((size, size), F, np.uint8)
    codes[unseen_from_row:] = U
    known, occ = robot_planes(codes)
    return map_view(known, occ, np.zeros_like(known), clear_of(codes == O, 1.0 / res), size, size, res=res)


_P = Params(method=CAMERA, mode=ROBOT_MAP, replan=10.0, reach=0.5, lookahead=1.0, turn=0.6, v_max=0.6, w_max=1.25,
            dt=0.5, deadline_speed=0.5, deadline_slack=20.0, radius=0.35, substep=0.25, margin=0.01, recovery=True)


def test_a_step_inside_the_stops_margin_keeps_off_cells_no_sensor_has_seen():
    # Regression (nav2_warehouse at 0.03 m, the guide-driven selector with its path at
    # 0.02 m): the LiDAR stop held the robot before a shelf whose corner no beam had
    # hit, the guide's follower took the step instead (``NarrowPass``), the map check
    # let it (those unseen cells lay beside no sensed obstacle) and it drove into the
    # corner. Here the cells from y = 1.6 m up are unseen, the robot at (1.5, 1.0) m
    # heads +y: the step of 0.6 m/s x 0.5 s ends 0.3 m from them, under the radius and a
    # millimetre; at half the speed 0.45 m.
    m = _open_room(16)
    assert safe_speed(m, _P, 1.5, 1.0, math.pi / 2, 0.6, 0.0) == 0.6  # unseen cells beside nothing: no bar
    assert safe_speed(m, _P, 1.5, 1.0, math.pi / 2, 0.6, 0.0, True) == 0.3
    # A robot 0.3 m from them keeps that distance: no step towards them; away from them
    # at half speed, as near an obstacle (the first try asks for the radius and a mm).
    assert safe_speed(m, _P, 1.5, 1.3, math.pi / 2, 0.6, 0.0, True) == 0.0
    assert safe_speed(m, _P, 1.5, 1.3, -math.pi / 2, 0.6, 0.0, True) == 0.3
    assert safe_speed(m, _P, 1.5, 1.3, -math.pi / 2, 0.6, 0.0) == 0.6


def test_point_clear_of_unseen_cells_matches_their_squares():
    # A slow reference: the disc overlaps the square of an unseen cell (or lies partly
    # outside the grid) when its centre is nearer than ``need`` to it.
    rng = np.random.default_rng(5)
    rows, cols, res = 9, 11, 0.2
    outcomes = set()
    for _ in range(20):
        codes = np.where(rng.random((rows, cols)) < 0.15, U, F).astype(np.uint8)
        known, occ = robot_planes(codes)
        searched = set_bits((codes == U) & (rng.random((rows, cols)) < 0.3))  # the camera's cells count as seen
        unseen = (codes == U) & ~unpack_plane(searched, rows, cols)
        m = map_view(known, occ, searched, clear_of(codes == O, 5.0), rows, cols, res=res)
        for x, y, need in zip(rng.uniform(0, cols * res, 30), rng.uniform(0, rows * res, 30), rng.uniform(0, 0.5, 30)):
            want = True
            for r in range(int(math.floor((y - need) / res)), int(math.floor((y + need) / res)) + 1):
                for c in range(int(math.floor((x - need) / res)), int(math.floor((x + need) / res)) + 1):
                    d = math.hypot(max(c * res - x, 0.0, x - (c + 1) * res), max(r * res - y, 0.0, y - (r + 1) * res))
                    outside = not (0 <= r < rows and 0 <= c < cols)
                    if d < need and (outside or unseen[r, c]):
                        want = False
            assert point_clear(m, x, y, need, True, True) == want, (x, y, need)
            outcomes.add(want)
    assert outcomes == {True, False}  # the draws meet both answers


def test_the_follower_does_not_drive_into_a_hole_no_beam_has_crossed():
    # Regression (nav2_warehouse at 0.03 m, camera frontier, 1 of 96 real-map episodes
    # collided): a 6 cm speck lay in a hole of the robot's free cells between two of the
    # 36 beams, beside no sensed obstacle, and the follower drove into it at full speed.
    # Here 0.1 m cells, a 2 x 2 hole at x 1.7-1.9, y 1.5-1.7 m beside the path up x =
    # 1.55 m; from y = 0.95 m the full step (0.3 m) brings the disc within 0.35 m of it,
    # half of it does not. Without the hole the step is the full one.
    codes = np.full((30, 30), F, np.uint8)
    path = [(r, 15) for r in range(9, 26)]
    assert follow_on(codes, 0.1, (1.55, 0.95, math.pi / 2), path)[0] == pytest.approx(0.6)
    codes[15:17, 17:19] = U
    assert follow_on(codes, 0.1, (1.55, 0.95, math.pi / 2), path)[0] == pytest.approx(0.3)
