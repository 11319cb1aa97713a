"""``FrontierPolicy`` and the planner kernel driving a real ``BatchSim`` on tiny literal
worlds: coverage without collisions, exhaustion, per-episode alpha, bad input,
determinism, batch = singles, and that the planners never read the ground truth
(while the oracles do)."""

import math

import numba
import numpy as np
import pytest

from tests.frontier.maps import set_bits, world_from_rows
from toolkit.errors import AutosearchError
from toolkit.frontier import planner
from toolkit.frontier.policy import METHODS, FrontierConfig, FrontierPolicy
from toolkit.rollout.config import RolloutConfig
from toolkit.rollout.driver import run_episodes
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.bits import unpack_plane
from toolkit.sim.config import SimConfig
from toolkit.sim.rng import POLICY_STREAM, episode_states, uniform
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

COVERAGE = EPISODE_FIELDS.index("coverage")


def begin(pol, env_ids=(0,), episodes=None, seed=0):
    """Start episodes in ``env_ids`` with the policy streams of ``episodes`` (default:
    the env ids) of ``seed``."""
    ids = np.asarray(env_ids, np.int64)
    pol.begin_episodes(ids, episode_states(seed, ids if episodes is None else episodes, POLICY_STREAM))

# Worlds, ASCII art with line k = row k ('#' wall, '.' free), 0.5 m cells.

# An L: a 22 x 5-cell hall (rows 1..5) and a 9-cell-wide wing north of it (rows 6..14,
# cols 7..15). The start looks north up the wing. 191 reachable free cells.
L_WORLD = world_from_rows([
    "########################",
    "#......................#",
    "#......................#",
    "#......................#",
    "#......................#",
    "#......................#",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "#######.........########",
    "########################"], (5.0, 6.0, 1.57), name="L")

# Two halls joined around the end of a wall (col 11, rows 4..12), a 2 x 2 pillar in the
# east hall.
TWO_HALLS = world_from_rows([
    "########################",
    "#......................#",
    "#......................#",
    "#......................#",
    "#..........#...........#",
    "#..........#...........#",
    "#..........#...........#",
    "#..........#.....##....#",
    "#..........#.....##....#",
    "#..........#...........#",
    "#..........#...........#",
    "#..........#...........#",
    "#..........#...........#",
    "#......................#",
    "#......................#",
    "########################"], (1.5, 1.5, 0.0), name="two-halls")

# A corridor (rows 1..3) under three rooms (cols 1..7, 9..15, 17..26) and a hall on top
# (rows 15..18, cols 1..15); every door is 3 cells wide.
ROOMS = world_from_rows([
    "############################",
    "#..........................#",
    "#..........................#",
    "#..........................#",
    "####...#####...#####...#####",
    "#.......#.......#..........#",
    "#.......#.......#..........#",
    "#.......#.......#..........#",
    "#.......#.......#..........#",
    "#.......#.......#..........#",
    "#.......#.......#..........#",
    "#.......#.......####...#####",
    "#.......#.......#..........#",
    "#.......#.......#..........#",
    "####...##.......#..........#",
    "#...............#..........#",
    "#...............#..........#",
    "#...............#..........#",
    "#...............#..........#",
    "############################"], (2.0, 8.0, 0.0), name="rooms")

# A closed 3 m x 3 m room (6 x 6 free cells).
CLOSET = world_from_rows([
    "########",
    "#......#",
    "#......#",
    "#......#",
    "#......#",
    "#......#",
    "#......#",
    "########"], (2.0, 2.0, 0.0), name="closet")


def episode(world, method, alpha, steps, config=None, policy_config=None):
    """Run one env for ``steps`` steps (an episode of exactly that length). Returns
    (sim, policy, actions (steps, 2), terminated (steps,), final coverage)."""
    cfg = config or SimConfig(crop_size=0, max_steps=steps)
    sim = BatchSim([world], cfg, num_envs=1)
    obs = sim.reset()
    pol = FrontierPolicy(sim, method, (alpha, alpha), policy_config)
    begin(pol)
    actions, term, cov = [], [], None
    for _ in range(steps):
        a = pol.act(obs, sim).copy()
        actions.append(a[0])
        obs, _, t, _, info = sim.step(a)
        term.append(t[0])
        if info["done"][0]:
            cov = info["episode"][0, COVERAGE]
    return sim, pol, np.array(actions), np.array(term), cov


# --- coverage ---------------------------------------------------------------------
# Measured on L_WORLD over a 300-step episode at alpha = 0, 0.25, 0.5, 0.75, 1 (numba
# and pure Python agree), coverage = searched / reachable free:
#   camera-frontier         0.984 1.000 1.000 1.000 1.000
#   map-frontier            0.806 0.775 0.775 0.775 0.775
#   oracle-camera-frontier  0.974 0.974 1.000 1.000 1.000
#   oracle-map-frontier     0.806 0.764 0.764 0.764 0.764
# and no collision in any. (With the earlier straight-to-lookahead follower: 0.99-1.0,
# 0.81-0.88, 0.98-1.0, 0.78-0.81.) The camera planners go on until no traversable
# unsearched cell borders the searched area, so all but a few wall-side cells are
# searched: bar 0.95. The map planners stop as soon as the 100 m LiDAR has mapped the L
# (about step 30) and have searched only what the camera saw on the way, about three
# quarters: bar 0.7 (the paper's MFE is the weaker baseline for this reason).
THRESHOLD = {"camera-frontier": 0.95, "map-frontier": 0.7, "oracle-camera-frontier": 0.95,
             "oracle-map-frontier": 0.7}


@pytest.mark.parametrize("method", list(METHODS))
def test_each_method_searches_the_l_world_without_collision(method):
    sim, pol, actions, term, cov = episode(L_WORLD, method, 0.5, 300)
    assert not term.any()
    assert cov is not None and cov >= THRESHOLD[method]
    assert pol.decisions[0] >= 3  # it planned several waypoints, not one
    # within the simulator's limits
    assert (actions[:, 0] >= 0).all() and (actions[:, 0] <= 0.6 + 1e-12).all()
    assert (np.abs(actions[:, 1]) <= 1.25 + 1e-12).all()


@pytest.mark.parametrize("method, alpha", [("map-frontier", 0.5), ("camera-frontier", 0.0)])
def test_no_collision_round_the_end_of_a_wall(method, alpha):
    # Regression: with a follower that aimed straight at the first path point 1 m away,
    # map frontier at alpha 0.5 hit the end of the wall (4, 11) at step 24 (and 12
    # times in 300 steps; camera frontier at alpha 0: 5 times): round the corner from
    # (2, 11) to (4, 13) the chord passes the wall's corner (6.0, 2.0) 0.354 m from the
    # cell centres, and a robot a few cm off them touches it (radius 0.35 m).
    *_, term, cov = episode(TWO_HALLS, method, alpha, 300)
    assert not term.any()
    assert cov >= 0.6  # and it did explore (measured 0.749 and 0.993)


# --- exhaustion ---------------------------------------------------------------------
@pytest.mark.parametrize("method", ["camera-frontier", "map-frontier"])
def test_exhaustion_in_a_closed_room(method):
    # The 3 x 3 m closet: the map is complete after the first scan (36 beams from
    # (2, 2) cross every cell), so the map frontier has no candidate at step 0; the
    # camera frontier turns and moves about until no candidate is left. Before giving
    # up each turns once round in place (ceil(2 pi / (1.25 rad/s * 0.5 s)) = 11 steps)
    # and plans again; then, exhausted, the robot stands still, exactly, for the rest
    # of the episode.
    steps = 80
    sim = BatchSim([CLOSET], SimConfig(crop_size=0, max_steps=steps), num_envs=1)
    obs = sim.reset()
    pol = FrontierPolicy(sim, method, (0.5, 0.5))
    begin(pol)
    first = None
    info = None
    turns = 0
    for k in range(steps):
        a = pol.act(obs, sim).copy()
        if pol.exhausted[0] and first is None:
            first = k
        if first is not None:
            assert pol.exhausted[0] and a[0, 0] == 0.0 and a[0, 1] == 0.0
        else:
            assert a[0, 0] != 0.0 or a[0, 1] != 0.0
        turns += pol.state.recovered[0] and a[0, 0] == 0.0 and a[0, 1] == 1.25
        obs, _, term, _, info = sim.step(a)
        assert not term[0]
    assert info["done"][0] and not info["episode"][0, EPISODE_FIELDS.index("collisions")]
    cov = info["episode"][0, COVERAGE]
    assert turns == 11  # the recovery turn, once
    if method == "map-frontier":
        assert first == 11 and pol.decisions[0] == 2
    else:
        assert 11 < first < 70 and pol.decisions[0] >= 3 and cov >= 35 / 36
    ep = pol.episode_info(np.flatnonzero(info["done"]))
    assert ep["exhausted"].tolist() == [True]
    # map frontier's paper rule: no map frontier left; the camera frontier ran out of both
    assert ep["map_complete"].tolist() == [method == "map-frontier"]
    assert ep["alpha"].tolist() == [0.5] and ep["decisions"][0] == pol.decisions[0]
    # A new episode starts afresh: counters cleared, replanned.
    begin(pol, episodes=[1])
    a = pol.act(obs, sim)
    assert pol.decisions[0] == 1 and not pol.exhausted[0]
    if method == "map-frontier":  # nothing to plan: the recovery turn begins
        assert pol.state.recovered[0] and a[0].tolist() == [0.0, 1.25]


def hand_state(world, known_free, known_occ, searched):
    """A one-env sim on ``world`` right after reset, its robot layers replaced by the
    given bool (rows, cols) masks (the policy reads nothing else but the pose)."""
    sim = BatchSim([world], SimConfig(crop_size=0), num_envs=1)
    obs = sim.reset()
    sim.known[0] = set_bits(known_free | known_occ)
    sim.occupied[0] = set_bits(known_occ)
    sim.searched[0] = set_bits(searched)
    return sim, obs


def test_camera_frontier_does_not_give_up_beside_an_unsearched_cell():
    # Closet, robot at its start cell (4, 4). Robot map: everything known (walls on the
    # border); searched: every free cell but (4, 5), right beside the robot. (4, 5) is
    # traversable (its 3 x 3 is free), unsearched, with searched neighbours: a camera
    # candidate, at path cost 100 < min_cost 200. Regression: ``choose`` skipped it,
    # found nothing else and the env was exhausted a turn away from finishing the room;
    # now candidates under min_cost are the planner's last resort.
    free = CLOSET.grid == 0
    searched = free.copy()
    searched[4, 5] = False
    sim, obs = hand_state(CLOSET, free, ~free, searched)
    assert (int(sim.pose[0, 1] / 0.5), int(sim.pose[0, 0] / 0.5)) == (4, 4)
    pol = FrontierPolicy(sim, "camera-frontier", (0.5, 0.5))
    begin(pol)
    pol.act(obs, sim)
    assert not pol.exhausted[0]


def test_camera_frontier_does_not_give_up_with_a_reachable_map_frontier():
    # L world, the robot moved into the hall at (3, 10). Robot map: the hall (rows 1..5)
    # known free, its walls (row 0, cols 0 and 23, row 6 but the opening cols 7..15)
    # known occupied, the hall all searched; the wing (rows 6..14) unknown.
    # Traversable: hall rows 2..4, cols 2..21, and (5, 8..14) under the opening
    # (unknown neighbours do not block). Every traversable cell is searched and unknown
    # cells are never traversable, so there is no camera candidate; but (5, 8..14) have
    # an unknown 4-neighbour: a map frontier into the unexplored wing. Regression: the
    # camera frontier reported exhaustion here (seen in runs at coverage 0.45-0.68);
    # now it falls back to map frontiers before it gives up.
    g = L_WORLD.grid
    hall = np.zeros(g.shape, bool)
    hall[0:7, :] = True
    known_free = hall & (g == 0)
    known_free[6, :] = False
    known_occ = hall & (g == 1)
    sim, obs = hand_state(L_WORLD, known_free, known_occ, known_free)
    sim.pose[0] = (5.25, 1.75, 0.0)  # cell (3, 10)
    map_pol = FrontierPolicy(sim, "map-frontier", (0.5, 0.5))
    begin(map_pol)
    map_pol.act(obs, sim)
    assert not map_pol.exhausted[0] and map_pol.state.waypoint[0] // 24 == 5  # the map frontier is there
    pol = FrontierPolicy(sim, "camera-frontier", (0.5, 0.5))
    begin(pol)
    pol.act(obs, sim)
    assert not pol.exhausted[0]


# --- alpha --------------------------------------------------------------------------
def alphas_of_run(alpha_range, episodes, envs, seed):
    """Alpha of each episode of a driver run on L_WORLD (5-step episodes)."""
    cfg = RolloutConfig(method="camera-frontier", alpha_range=alpha_range, seed=seed,
                        sim=SimConfig(crop_size=0, max_steps=5))
    got = {}
    run_episodes(WorldBank([L_WORLD]), cfg.sim, range(episodes), seed, envs, cfg=cfg,
                 on_episode=lambda e: got.__setitem__(e.episode, e.info["alpha"]))
    return [got[j] for j in range(episodes)]


def test_alpha_is_drawn_per_episode_from_its_stream():
    # Episode j's alpha = lo + (hi - lo) * the first uniform of its policy stream
    # episode_states(seed, [j], POLICY_STREAM), whatever the number of envs.
    lo, hi = 0.25, 0.75
    alphas = alphas_of_run((lo, hi), 16, 8, seed=3)
    state = episode_states(3, range(16), POLICY_STREAM)
    assert alphas == [lo + (hi - lo) * uniform(state, j) for j in range(16)]
    assert all(lo <= a <= hi for a in alphas) and len(set(alphas)) == 16
    assert alphas_of_run((lo, hi), 16, 3, seed=3) == alphas


def test_fixed_alpha_when_lo_equals_hi():
    assert alphas_of_run((0.3, 0.3), 7, 4, seed=11) == [0.3] * 7


# --- bad input ----------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    ({"method": "frontier"}, "unknown method"),
    ({"alpha_range": (-0.1, 0.5)}, r"\[0, 1\]"),
    ({"alpha_range": (0.5, 1.2)}, r"\[0, 1\]"),
    ({"alpha_range": (math.nan, 0.5)}, r"\[0, 1\]"),
    ({"alpha_range": (0.7, 0.3)}, "LO must not exceed HI"),
])
def test_bad_input_raises_the_project_error(kwargs, match):
    sim = BatchSim([CLOSET], SimConfig(crop_size=0), num_envs=1)
    with pytest.raises(AutosearchError, match=match):
        FrontierPolicy(sim, **({"method": "camera-frontier"} | kwargs))


@pytest.mark.parametrize("field, value", [("clearance", -0.1), ("replan_interval", 0), ("utility_radius", -5.0),
                                          ("inflation_radius", 0.0), ("plan_resolution", -0.5)])
def test_bad_planner_config_raises_the_project_error(field, value):
    with pytest.raises(AutosearchError, match=f"FrontierConfig.{field} must be positive"):
        FrontierConfig(**{field: value})
    FrontierConfig(clearance=0.0)  # a zero clearance is allowed


def test_discrete_action_sim_is_refused():
    sim = BatchSim([CLOSET], SimConfig(crop_size=0, discrete_actions=True), num_envs=1)
    with pytest.raises(AutosearchError, match="discrete_actions=False"):
        FrontierPolicy(sim, "camera-frontier")


# --- determinism, batch = singles -----------------------------------------------------
BANK = [L_WORLD, TWO_HALLS, ROOMS]
BANK_CFG = SimConfig(crop_size=0, max_steps=60, random_start=True)


def actions_of(sim, pol, steps, seed=0, before_step=None):
    """Actions of ``steps`` autoreset steps; env i's k-th episode (counting from the
    batch's ``env_offset``) takes the policy stream 1000 (offset + i) + k of ``seed``;
    ``before_step(t)`` is called before step t."""
    obs = sim.reset()
    count = np.zeros(sim.num_envs, np.int64)
    ids = np.arange(sim.num_envs)
    begin(pol, ids, 1000 * (sim.env_offset + ids), seed)
    out = []
    for t in range(steps):
        if before_step is not None:
            before_step(t)
        a = pol.act(obs, sim).copy()
        out.append(a)
        obs, _, _, _, info = sim.step(a)
        done = np.flatnonzero(info["done"])
        if len(done):
            count[done] += 1
            begin(pol, done, 1000 * (sim.env_offset + done) + count[done], seed)
    return np.array(out)


@pytest.mark.parametrize("method", list(METHODS))
def test_same_seeds_same_actions(method):
    runs = []
    for _ in range(2):
        sim = BatchSim(BANK, BANK_CFG, num_envs=3, seed=4)
        pol = FrontierPolicy(sim, method, (0.0, 1.0))
        runs.append(actions_of(sim, pol, 200, seed=9))
    assert np.array_equal(runs[0], runs[1])
    assert np.abs(runs[0]).sum() > 0  # they moved
    # other policy streams draw other alphas (and so, here, other actions)
    sim = BatchSim(BANK, BANK_CFG, num_envs=3, seed=4)
    pol = FrontierPolicy(sim, method, (0.0, 1.0))
    assert not np.array_equal(actions_of(sim, pol, 200, seed=10), runs[0])


def test_search_stamps_that_pass_their_limit_start_again_and_change_nothing():
    # The searches' int32 buffers take a new stamp per search: a plan that finds a
    # thread's stamp past the limit clears them and starts again from 0. Jumped to the
    # limit at step 100, the stamps begin again below those the first 100 steps wrote:
    # without the clearing their entries would count as this search's.
    sim = BatchSim(BANK, BANK_CFG, num_envs=3, seed=4)
    pol = FrontierPolicy(sim, "camera-frontier", (0.0, 1.0))
    want = actions_of(sim, pol, 200, seed=9)
    sim = BatchSim(BANK, BANK_CFG, num_envs=3, seed=4)
    pol = FrontierPolicy(sim, "camera-frontier", (0.0, 1.0))
    jumped = []

    def jump(step):
        if step == 100:
            jumped.append(pol._scratch.stamps.max())
            pol._scratch.stamps[:] = planner._STAMP_LIMIT - 2

    got = actions_of(sim, pol, 200, seed=9, before_step=jump)
    assert jumped[0] > 100 and pol._scratch.stamps.min() < jumped[0]  # they started again
    assert np.array_equal(got, want)
    # What starts them again, on one thread's buffers of another: clear only past the limit.
    sc = pol._scratch
    for buf in (sc.fine, sc.graph, sc.mark):
        buf[:] = 7
    sc.stamps[:] = planner._STAMP_LIMIT
    planner._restart_stamps(sc, 0)
    assert sc.stamps[0] == planner._STAMP_LIMIT and (sc.graph[0] == 7).all()
    sc.stamps[0] += 1
    planner._restart_stamps(sc, 0)
    assert sc.stamps[0] == 0 and (sc.fine[0] == -1).all() and (sc.graph[0] == -1).all() and (sc.mark[0] == -1).all()
    if sc.stamps.shape[0] > 1:  # the other threads' are theirs
        assert (sc.graph[1] == 7).all() and sc.stamps[1] == planner._STAMP_LIMIT


@pytest.mark.parametrize("method", ["camera-frontier", "oracle-map-frontier"])
def test_batch_equals_single_envs(method):
    # 150 steps of 60-step episodes with random starts: every env replans across
    # episode and world boundaries and draws a new alpha each episode; env i alone
    # (env_offset = i, the same world, the same policy streams) must act identically.
    sim = BatchSim(BANK, BANK_CFG, num_envs=3, seed=6)
    pol = FrontierPolicy(sim, method, (0.0, 1.0))
    batch = actions_of(sim, pol, 150, seed=2)
    alphas = pol.alpha.copy()
    for i in range(3):
        single = BatchSim(BANK, BANK_CFG, num_envs=1, seed=6, env_offset=i, world_ids=[i])
        spol = FrontierPolicy(single, method, (0.0, 1.0))
        assert np.array_equal(actions_of(single, spol, 150, seed=2)[:, 0], batch[:, i])
        assert spol.alpha[0] == alphas[i]


@pytest.mark.jit_only
def test_actions_do_not_depend_on_the_thread_count():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    before = numba.get_num_threads()
    runs = []
    try:
        for k in (1, 2):
            sim = BatchSim(BANK, BANK_CFG, num_envs=6, seed=8, num_threads=k)
            pol = FrontierPolicy(sim, "camera-frontier", (0.0, 1.0))
            runs.append(actions_of(sim, pol, 150, seed=5))
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(runs[0], runs[1])


# --- deadline and blacklist -----------------------------------------------------------
def frozen(policy_config, steps):
    """Call the policy every step but keep the robot still (zero actions): a robot
    that cannot make progress towards its waypoint."""
    sim = BatchSim([L_WORLD], SimConfig(crop_size=0, max_steps=1000), num_envs=1)
    obs = sim.reset()
    pol = FrontierPolicy(sim, "camera-frontier", (0.5, 0.5), policy_config)
    begin(pol)
    st = pol.state
    first_wp, deadline, cost, black_at = None, None, None, None
    for k in range(steps):
        pol.act(obs, sim)
        if k == 0:
            first_wp, deadline, cost = int(st.waypoint[0]), int(st.deadline[0]), st.stats[0, 3]
        if black_at is None and st.n_black[0] > 0:
            black_at = k
        obs, *_ = sim.step(np.zeros((1, 2)))
    return pol, first_wp, deadline, cost, black_at


def test_a_waypoint_not_reached_in_time_is_blacklisted():
    # Without periodic replans the deadline runs out: planned at call 0 with deadline D
    # = int(cost * 0.5 m / (0.5 * 0.6 m/s) / 0.5 s) + 20, decremented once per later
    # call, blacklisted at call D.
    pol, wp, deadline, cost, black_at = frozen(FrontierConfig(replan_interval=1000), 200)
    assert cost >= 2 and deadline == int(cost * 0.5 / (0.5 * 0.6) / 0.5) + 20
    assert black_at == deadline
    assert pol.state.n_black[0] >= 1 and pol.state.black[0, 0] == wp
    assert int(pol.state.waypoint[0]) != wp  # and it planned elsewhere


def test_a_stuck_robot_blacklists_its_waypoint_with_the_default_config():
    # Regression: every periodic replan (each 10 calls) reset the deadline, which is at
    # least 20 steps, so a stuck robot never blacklisted its waypoint. Now a replan to
    # the same waypoint keeps the deadline, which counts down on the other calls: with
    # D = 26, calls 1..9, 11..19 and 21..28 count down (replans at 10 and 20), so the
    # waypoint is blacklisted at call 28.
    pol, wp, deadline, cost, black_at = frozen(None, 200)
    assert deadline == 26
    assert black_at == 28
    assert pol.state.black[0, 0] == wp


# --- the planners never read the ground truth -------------------------------------------
def far_world(grid=None):
    """38 x 56 cells: a hall with pillars (rows 1..24, cols 1..28, start at its
    south-west corner), whose only exit (cols 24..26 of its north wall) leads north, east
    and back south along a corridor into a hidden hall (rows 1..24, cols 32..48) east
    of it, behind a 3-cell wall."""
    if grid is None:
        grid = np.ones((38, 56), np.uint8)
        grid[1:25, 1:29] = 0
        for r0, c0 in [(6, 6), (6, 14), (6, 21), (13, 6), (13, 14), (13, 21), (19, 10), (19, 18)]:
            grid[r0:r0 + 2, c0:c0 + 2] = 1
        grid[25:36, 24:27] = 0
        grid[33:36, 24:52] = 0
        grid[1:36, 49:52] = 0
        grid[1:25, 32:49] = 0
    return World(grid, 0.5, (0.0, 0.0), (1.5, 1.5, 0.8), name="far")


def record(world, method, cfg, steps):
    sim = BatchSim([world], cfg, num_envs=1)
    obs = sim.reset()
    pol = FrontierPolicy(sim, method, (0.5, 0.5))
    begin(pol)
    acts, poses, layers = [], [], []
    for _ in range(steps):
        a = pol.act(obs, sim).copy()
        acts.append(a)
        poses.append(sim.pose[0].copy())
        layers.append(np.concatenate([sim.known[0], sim.occupied[0], sim.searched[0]]))
        obs, _, term, _, info = sim.step(a)
        assert not info["done"][0]  # one episode: the layers only grow
    return sim, np.array(acts), np.array(poses), np.array(layers)


# CFE with the default 100 m LiDAR; MFE heads for the map frontier and maps this world
# within 150 steps with it, so it runs with a 5 m LiDAR (the camera's range) to leave a
# region unseen.
@pytest.mark.parametrize("method, lidar_range", [("camera-frontier", 100.0), ("map-frontier", 5.0)])
def test_planners_ignore_ground_truth_they_have_not_sensed(method, lidar_range):
    cfg = SimConfig(crop_size=0, max_steps=1000, lidar_range=lidar_range)
    steps = 150
    a = far_world()
    sim, acts, poses, layers = record(a, method, cfg, steps)
    rows, cols = a.grid.shape
    # Cells unknown to the robot map at every step (the map only grows within the
    # episode, so: unknown at the end), never searched, and more than camera range +
    # 1 m from every pose the robot had: no sensor of the simulator touches them.
    unknown = ~unpack_plane(sim.known[0], rows, cols) & ~unpack_plane(sim.searched[0], rows, cols)
    rr, cc = np.mgrid[0:rows, 0:cols]
    gap = np.full((rows, cols), np.inf)
    for x, y, _ in poses:
        gap = np.minimum(gap, np.hypot((cc + 0.5) * 0.5 - x, (rr + 0.5) * 0.5 - y))
    hidden = unknown & (gap > cfg.camera_range + 1.0)
    assert (hidden & (a.grid == 0)).sum() >= 150  # a real, reachable region (measured 477 and 326)
    assert (hidden & (a.grid == 1)).sum() >= 150
    flipped = a.grid.copy()
    flipped[hidden] = 1 - flipped[hidden]  # hidden halls walled up, hidden walls opened
    b = far_world(flipped)
    _, acts_b, _, layers_b = record(b, method, cfg, steps)
    assert np.array_equal(layers_b, layers)  # the change was invisible to the sensors
    assert np.array_equal(acts_b, acts)  # and to the planner


# The oracles do read it. WINDOW: a west hall (rows 1..9, cols 1..9), the robot at
# (5, 4) looking east through a 1-cell window (5, 10) into an east hall (cols 11..20);
# the halls are joined only by a corridor that leaves the west hall north (cols 1..3),
# turns east at rows 12..14 and comes down into the east hall (cols 11..13). In world B
# the corridor is walled at cols 7..8 of rows 12..14: cells that no sensor has reached
# at step 0 (the test checks the robot's layers are identical).
WINDOW_ART = [
    "##########################",
    "#.........#..........#####",
    "#.........#..........#####",
    "#.........#..........#####",
    "#.........#..........#####",
    "#....................#####",
    "#.........#..........#####",
    "#.........#..........#####",
    "#.........#..........#####",
    "#.........#..........#####",
    "#...#######...############",
    "#...#######...############",
    "#.............############",
    "#.............############",
    "#.............############",
    "##########################"]


def first_decision(world, method):
    sim = BatchSim([world], SimConfig(crop_size=0), num_envs=1)
    obs = sim.reset()
    pol = FrontierPolicy(sim, method, (0.5, 0.5))
    begin(pol)
    a = pol.act(obs, sim).copy()
    layers = np.concatenate([sim.known[0], sim.occupied[0], sim.searched[0]])
    return layers, int(pol.state.waypoint[0]), pol.state.stats[0].copy(), a


@pytest.mark.parametrize("method, oracle", [("camera-frontier", "oracle-camera-frontier"),
                                            ("map-frontier", "oracle-map-frontier")])
def test_oracles_read_the_ground_truth_where_the_robot_has_not_looked(method, oracle):
    start = (2.25, 2.75, 0.0)
    a = world_from_rows(WINDOW_ART, start, name="A")
    grid = a.grid.copy()
    grid[12:15, 7:9] = 1
    b = World(grid, 0.5, (0.0, 0.0), start, name="B")
    la, wa, sa, aa = first_decision(a, method)
    lb, wb, sb, ab = first_decision(b, method)
    assert np.array_equal(la, lb)
    hidden = ~unpack_plane(la[:len(la) // 3], 16, 26)
    assert hidden[12:15, 7:9].all()  # the changed cells are unknown to the robot
    # the robot-map planner: the same decision
    assert wa == wb and np.array_equal(sa, sb) and np.array_equal(aa, ab)
    # the oracle plans on the ground truth: in A the east hall (seen through the
    # window) and the corridor are reachable, in B they are cut off, so fewer cells are
    # settled and fewer candidates found (measured: camera 29 -> 17, map 71 -> 4).
    _, wa, sa, _ = first_decision(a, oracle)
    _, wb, sb, _ = first_decision(b, oracle)
    assert sa[0] > sb[0]
    if oracle == "oracle-camera-frontier":
        # ... and it changes the choice (measured): (7, 7) in A, (5, 6) in B
        assert (divmod(wa, 26), divmod(wb, 26)) == ((7, 7), (5, 6))
