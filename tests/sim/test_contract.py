"""Contract every BatchSim honours: random rollouts stay finite and in range; the same
seed gives bit-identical trajectories with 1 or 2 threads; a batch of N equals N
single envs; the reset hook is respected; bad input is refused at the boundary."""

import numba
import numpy as np
import pytest

from toolkit.errors import AutosearchError
from toolkit.sim.batch import BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World


def rooms(name, rows, cols, seed):
    """A walled room with random pillars, start in a cleared corner."""
    rng = np.random.default_rng(seed)
    g = np.zeros((rows, cols), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    g[rng.random((rows, cols)) < 0.04] = 1
    g[1:6, 1:6] = 0
    return World(g, 0.5, (0.0, 0.0), (1.5, 1.5, 0.3), name=name)


WORLDS = [rooms("a", 30, 40, 1), rooms("b", 50, 24, 2), rooms("c", 36, 36, 3)]
CFG = SimConfig(max_steps=60, lidar_beams=16, crop_size=12, crop_scales=(1, 3), random_start=True)


def rollout(sim, steps, seed):
    rng = np.random.default_rng(seed)
    trace = []
    obs = sim.reset()
    trace.append({k: v.copy() for k, v in obs.items()})
    for _ in range(steps):
        n = sim.num_envs
        a = np.stack([rng.uniform(-0.1, 0.7, n), rng.uniform(-1.5, 1.5, n)], 1)
        obs, r, term, trunc, info = sim.step(a)
        trace.append({k: v.copy() for k, v in obs.items()} | {
            "reward": r.copy(), "term": term.copy(), "trunc": trunc.copy(), "pose": sim.pose.copy(),
            "episode": np.where(info["done"][:, None], info["episode"], 0.0)})
    return trace


def test_random_rollouts_are_finite_and_in_range():
    sim = BatchSim(WORLDS, CFG, num_envs=6, seed=5)
    trace = rollout(sim, 200, 0)
    ends = 0
    for frame in trace[1:]:
        for key in ("lidar", "map", "searched", "time"):
            assert np.isfinite(frame[key]).all()
            assert frame[key].min() >= 0.0 and frame[key].max() <= 1.0
        assert set(np.unique(frame["map"])) <= {0.0, 0.5, 1.0}
        r = frame["reward"]
        assert ((r == -200.0) == frame["term"]).all()
        assert (r[~frame["term"]] >= 0).all()
        assert not (frame["term"] & frame["trunc"]).any()
        ends += int((frame["term"] | frame["trunc"]).sum())
    assert ends > 6  # 200 steps of 60-step episodes: every env ended at least once


@pytest.mark.jit_only
def test_same_seed_same_trajectory_with_one_or_two_threads():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    before = numba.get_num_threads()
    try:
        runs = [rollout(BatchSim(WORLDS, CFG, num_envs=8, seed=9, num_threads=k), 150, 1) for k in (1, 2)]
    finally:
        numba.set_num_threads(before)
    for f1, f2 in zip(*runs):
        for key in f1:
            assert np.array_equal(f1[key], f2[key]), key


def test_batch_equals_single_envs():
    batch = rollout(BatchSim(WORLDS, CFG, num_envs=4, seed=3, world_ids=[0, 1, 2, 0]), 130, 2)
    rng = np.random.default_rng(2)
    actions = [np.stack([rng.uniform(-0.1, 0.7, 4), rng.uniform(-1.5, 1.5, 4)], 1) for _ in range(130)]
    for i, w in enumerate([0, 1, 2, 0]):
        single = BatchSim(WORLDS, CFG, num_envs=1, seed=3, world_ids=[w], env_offset=i)
        single.reset()
        assert np.array_equal(single.obs["map"][0], batch[0]["map"][i])
        for t, a in enumerate(actions):
            _, r, term, trunc, _ = single.step(a[i : i + 1])
            frame = batch[t + 1]
            assert r[0] == frame["reward"][i] and term[0] == frame["term"][i]
            assert np.array_equal(single.pose[0], frame["pose"][i])
            assert np.array_equal(single.obs["searched"][0], frame["searched"][i])


def test_reset_hook_chooses_next_world_and_start():
    calls = []

    def hook(ids, sim):
        calls.append(ids.copy())
        sim.next_world[ids] = 2
        sim.next_start[ids] = (2.0, 2.5, 1.0)

    cfg = SimConfig(max_steps=5, crop_size=0)
    sim = BatchSim(WORLDS, cfg, num_envs=3, world_ids=[0, 1, 0], reset_hook=hook)
    sim.reset()  # the hook chooses the first worlds too (a curriculum needs it)
    assert [c.tolist() for c in calls] == [[0, 1, 2]]
    assert sim.world.tolist() == [2, 2, 2]
    assert sim.pose.tolist() == [[2.0, 2.5, 1.0]] * 3
    spin = np.tile([[0.0, 0.5]], (3, 1))
    for _ in range(5):
        sim.step(spin)
    assert [c.tolist() for c in calls] == [[0, 1, 2], [0, 1, 2]]
    assert sim.world.tolist() == [2, 2, 2]
    assert sim.pose.tolist() == [[2.0, 2.5, 1.0]] * 3
    assert np.isnan(sim.next_start).all()  # a start is used once


def test_the_crops_a_step_returns_are_those_of_a_fresh_observation():
    # The step kernel writes the crops of the envs it steps, the reset kernel those of
    # the envs it restarts; observe() recomputes every active env's from its state. An
    # idle env moved by hand and woken by the reset hook is observed too.
    woken = []

    def hook(ids, sim):
        if not sim.active[2] and sim.t.max() > 0:
            sim.active[2] = True
            woken.append(ids.copy())

    for pooled in (False, True):
        cfg = SimConfig(max_steps=12, lidar_beams=16, crop_size=10, crop_scales=(1, 2, 3), crop_pooling=pooled,
                        random_start=True)
        sim = BatchSim(WORLDS, cfg, num_envs=5, seed=4, reset_hook=hook)
        sim.reset()
        sim.active[2] = False
        sim.pose[2, :2] = sim.pose[0, :2]
        sim.pose[2, 2] += 1.0
        rng = np.random.default_rng(0)
        ends = 0
        for _ in range(40):
            obs, _, _, _, info = sim.step(np.stack([rng.uniform(0.0, 0.7, 5), rng.uniform(-1.5, 1.5, 5)], 1))
            ends += int(info["done"].sum())
            stepped = {k: obs[k].copy() for k in ("map", "searched", "time")}
            fresh = sim.observe()
            for key, value in stepped.items():
                assert np.array_equal(value, fresh[key]), key
        assert ends >= 10 and sim.active.all()
    assert len(woken) == 2  # once per config


def test_fixed_start_is_the_worlds():
    sim = BatchSim(WORLDS, SimConfig(crop_size=0), num_envs=3)
    sim.reset()
    assert sim.pose.tolist() == [list(w.start) for w in WORLDS]


@pytest.mark.parametrize(
    "actions, message",
    [
        (np.zeros((3, 3)), "shape \\(2, 2\\)"),
        (np.zeros((2, 2), np.int64), "float array"),
        (np.array([[0.1, np.nan], [0.0, 0.0]]), "NaN"),
        (np.array([[0.1, 0.0], [-np.inf, 0.0]], np.float32), "NaN or infinity"),
    ],
)
def test_bad_actions(actions, message):
    sim = BatchSim(WORLDS, SimConfig(crop_size=0), num_envs=2)
    sim.reset()
    with pytest.raises(AutosearchError, match=message):
        sim.step(actions)


@pytest.mark.parametrize("dtype", [np.float16, np.float32, np.float64])
def test_actions_are_clipped_to_the_limits_and_observed_over_them(dtype):
    config = SimConfig(crop_size=0)
    sim = BatchSim(WORLDS, config, num_envs=3)
    sim.reset()
    sim.active[2] = False  # an idle slot keeps its last action
    sim.obs["last_action"][2] = (0.25, -0.5)
    actions = np.array([[5.0, -9.0], [-1.0, 0.625], [1.0, 1.0]], dtype)
    obs = sim.step(actions)[0]
    assert sim._act[:2].tolist() == [[config.v_max, -config.w_max], [config.v_min, 0.625]]
    assert obs["last_action"].tolist() == [[1.0, -1.0], [0.0, 0.5], [0.25, -0.5]]


def test_bad_discrete_actions():
    sim = BatchSim(WORLDS, SimConfig(crop_size=0, discrete_actions=True), num_envs=2)
    sim.reset()
    with pytest.raises(AutosearchError, match="0..6"):
        sim.step(np.array([0, 7]))
    with pytest.raises(AutosearchError, match="integers"):
        sim.step(np.array([0.0, 1.0]))


def test_bad_worlds_and_configs():
    with pytest.raises(AutosearchError, match="empty"):
        BatchSim([], SimConfig())
    tiny = World(np.pad(np.zeros((3, 3), np.uint8), 1, constant_values=1), 0.5, (0, 0), (1.25, 1.25, 0), name="tiny")
    with pytest.raises(AutosearchError, match="too small|no room"):
        BatchSim([tiny], SimConfig(robot_radius=0.8))
    for bad in ({"dt": 0}, {"lidar_range": -1.0}, {"max_steps": 0}, {"lidar_beams": 0}, {"camera_range": float("nan")}):
        with pytest.raises(AutosearchError, match="must be a positive"):
            SimConfig(**bad)
    with pytest.raises(AutosearchError, match="world_ids"):
        BatchSim(WORLDS, SimConfig(), num_envs=2, world_ids=[0, 5])
    with pytest.raises(AutosearchError, match="unknown setting\\(s\\) speed in sim"):
        SimConfig.from_dict({"speed": 1})


def test_memory_per_env_on_a_600_cell_world():
    big = World(np.pad(np.zeros((598, 598), np.uint8), 1, constant_values=1), 0.5, (0, 0), (10.0, 10.0, 0), name="big")
    sim = BatchSim([big], SimConfig(crop_size=0), num_envs=2)
    # three bit planes of 600 * 600 / 8 = 45,000 bytes, plus a few hundred of state
    assert 135_000 <= sim.bytes_per_env < 136_000
    assert 4096 * sim.bytes_per_env < 4 * 2**30


def test_manual_reset_keeps_final_observation():
    cfg = SimConfig(max_steps=4, crop_size=6)
    sim = BatchSim(WORLDS, cfg, num_envs=2, autoreset=False)
    sim.reset()
    for _ in range(4):
        obs, _, _, trunc, info = sim.step(np.tile([[0.0, 0.5]], (2, 1)))
    assert trunc.all() and (sim.t == 4).all()
    final = obs["time"].copy()
    assert (final == 1.0).all()  # the last observation of the episode, not a new one
    obs = sim.reset_envs(np.array([True, False]))
    assert sim.t.tolist() == [0, 4] and obs["time"][:, 0].tolist() == [0.0, 1.0]


@pytest.mark.parametrize("start, message", [
    ((np.nan, 1.0, 0.0), None),  # NaN x: the default start
    ((1.5, np.inf, 0.0), "give finite x, y and yaw"),
    ((1.5, 1.5, np.nan), "give finite x, y and yaw"),
    ((-3.0, 1.5, 0.0), "outside world 'open'"),
    ((1.5, 99.0, 0.0), "outside world 'open'"),
    ((0.2, 1.5, 0.0), "inside or against a wall"),  # inside the border wall
    ((2.9, 3.2, 0.0), "inside or against a wall"),  # the disc overlaps the pillar 0.1 m away
])
def test_a_bad_next_start_is_refused_naming_the_env(start, message):
    g = np.zeros((10, 10), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    g[6, 6] = 1  # a pillar: cell (6, 6) spans x, y in [3.0, 3.5)
    world = World(g, 0.5, (0.0, 0.0), (1.5, 1.5, 0.0), name="open")

    def hook(ids, sim):
        sim.next_start[ids] = [(1.25, 1.25, 0.0), start][: len(ids)] if len(ids) == 2 else start

    sim = BatchSim([world], SimConfig(crop_size=0), num_envs=2, reset_hook=hook)
    if message is None:
        sim.reset()
        assert sim.pose[1].tolist() == [1.5, 1.5, 0.0] and sim.pose[0].tolist() == [1.25, 1.25, 0.0]
        return
    with pytest.raises(AutosearchError, match=f"next_start of env 1 .*{message}"):
        sim.reset()


def test_random_starts_use_the_configured_robot_radius():
    # Two 4 x 4 m rooms joined by a one-cell (0.5 m) door: a 0.2 m robot passes it, the
    # paper's 0.35 m robot does not. Random starts are drawn from the cells the
    # configured robot reaches that leave it START_MARGIN (0.15 m) more: both rooms for
    # the small robot, the first for the big one. The coverage denominator is what the
    # camera could search from where the robot goes (``toolkit.sim.searchable``).
    g = np.ones((10, 20), np.uint8)
    g[1:9, 1:9] = 0
    g[1:9, 11:19] = 0
    g[4, 9:11] = 0
    world = World(g, 0.5, (0.0, 0.0), (2.25, 2.25, 0.0), name="door")
    small = BatchSim([world], SimConfig(crop_size=0, robot_radius=0.2), num_envs=1)
    big = BatchSim([world], SimConfig(crop_size=0), num_envs=1)
    east = lambda sim: (sim.store.starts.cells % 20 >= 11).sum()  # noqa: E731
    # 0.2 + 0.15 m at 0.5 m cells is a plus of 5 cells: the inner 6 x 6 of each room and
    # the cells in front of the door; 0.35 + 0.15 m is the 3 x 3: the first inner 6 x 6
    assert east(small) == 36 + 1 and east(big) == 0
    assert small.store.starts.cells.size == 36 + 36 + 2 and big.store.starts.cells.size == 6 * 6
    # The small robot can search both rooms and the door; the big one its room, the door
    # and the 26 cells of the second room its camera (5 m) sees through the door.
    assert small.store.reachable_m2[0] == pytest.approx((64 + 64 + 2) * 0.25)
    assert big.store.reachable_m2[0] == pytest.approx((64 + 2 + 26) * 0.25)
