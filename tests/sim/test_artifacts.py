"""Artifacts found by the camera, on hand-made grids: the step of first sighting, an
artifact hidden behind a wall corner, the episode statistic, resets and batches."""

import numpy as np
import pytest

from tests.sim.reference import visible_cells
from toolkit.sim import batch as batch_mod
from toolkit.sim.artifacts import NOT_FOUND
from toolkit.sim.batch import EPISODE_FIELDS, BatchSim
from toolkit.sim.config import SimConfig
from toolkit.worldgen.artifacts import Artifact
from toolkit.worldgen.world import World

FOUND = EPISODE_FIELDS.index("artifacts_found")


def corridor_world(artifacts):
    """30 m x 12 m at 0.5 m, walled round; a wall block at x 10..11 m, y 7..12 m (rows
    14..23, cols 20..21) whose lower-left corner (10, 7) hides what lies behind it from a
    robot driving along y = 6.25."""
    g = np.zeros((24, 60), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    g[14:, 20:22] = 1
    return World(g, 0.5, (0.0, 0.0), (2.1, 6.25, 0.0), name="corridor", artifacts=artifacts)


AHEAD = Artifact("Rescue Randy Sitting", 15.25, 6.25)  # cell (12, 30), straight ahead
HIDDEN = Artifact("Vent", 11.25, 8.25)  # cell (16, 22), just past the wall's corner
AT_START = Artifact("Gas", 4.25, 6.75)  # cell (13, 8), in view from the start


def drive(sim, steps, v=0.5):
    for _ in range(steps):
        sim.step(np.tile([[v, 0.0]], (sim.num_envs, 1)))


def test_first_sighting_step_by_hand_and_by_the_camera_reference():
    world = corridor_world((AHEAD, HIDDEN, AT_START))
    cfg = SimConfig(crop_size=0, max_steps=40)
    sim = BatchSim([world], cfg, num_envs=1)
    sim.reset()
    # in view at the reset: found at step 0, counted, but not "new" (no reward for it)
    assert sim.artifact_step[0].tolist() == [NOT_FOUND, NOT_FOUND, 0]
    assert sim.artifacts_found[0] == 1 and sim.artifacts_new[0] == 0
    # 0.5 m/s for 0.5 s: x = 2.1 + 0.25 k after step k. The centre of AHEAD's cell,
    # (15.25, 6.25), is 13.15 - 0.25 k away: 5.15 m at k = 32, 4.90 m at k = 33, the
    # first step inside the 5 m range (straight ahead: in the field of view, nothing between).
    found_at = None
    hidden_in_range_and_fov = 0
    for k in range(1, 40):
        drive(sim, 1)
        x, y, yaw = sim.pose[0]
        seen = visible_cells(world.grid, x / 0.5, y / 0.5, yaw, 10.0, cfg.camera_fov)
        if found_at is None and (12, 30) in seen:
            found_at = k
        assert sim.artifacts_new[0] == (1 if k == 33 else 0)
        # the hidden one is within 5 m and 45 degrees of the heading for several steps,
        # but the wall's corner is in the way
        d = np.hypot(11.25 - x, 8.25 - y)
        if d <= 5.0 and (11.25 - x) >= d * np.cos(np.pi / 4):
            hidden_in_range_and_fov += 1
        assert (16, 22) not in seen
    assert x == pytest.approx(2.1 + 0.25 * 39)
    assert found_at == 33
    assert hidden_in_range_and_fov >= 8
    assert sim.artifact_step[0].tolist() == [33, NOT_FOUND, 0]
    assert sim.artifacts_found[0] == 2
    assert not sim.layer(0, "searched")[16, 22]  # the camera never searched it either


def test_episode_statistic_and_reset_clear_the_count():
    world = corridor_world((AHEAD, HIDDEN, AT_START))
    sim = BatchSim([world], SimConfig(crop_size=0, max_steps=40), num_envs=2)
    sim.reset()
    drive(sim, 39)
    _, _, _, trunc, info = sim.step(np.tile([[0.5, 0.0]], (2, 1)))
    assert trunc.all() and info["done"].all()
    assert info["episode"][:, FOUND].tolist() == [2.0, 2.0]
    # auto-reset: a new episode that has seen only AT_START
    assert sim.artifacts_found.tolist() == [1, 1]
    assert sim.artifact_step.tolist() == [[NOT_FOUND, NOT_FOUND, 0]] * 2


def test_inactive_envs_and_staggered_starts():
    world = corridor_world((AHEAD, AT_START))
    sim = BatchSim([world], SimConfig(crop_size=0, max_steps=100), num_envs=2)
    sim.reset()
    sim.stagger(np.array([0, 10]))
    assert sim.artifact_step.tolist() == [[NOT_FOUND, 0], [NOT_FOUND, 10]]
    sim.active[1] = False
    drive(sim, 33)
    assert sim.artifact_step.tolist() == [[33, 0], [NOT_FOUND, 10]]  # the idle slot saw nothing
    assert sim.artifacts_new.tolist() == [1, 0]


def test_a_batch_equals_single_envs_on_random_starts():
    rng = np.random.default_rng(1)
    g = np.zeros((40, 40), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    g[10:30, 20] = 1
    arts = tuple(Artifact("Gas", 0.5 * c + 0.25, 0.5 * r + 0.25) for r, c in [(5, 5), (25, 30), (35, 10), (15, 25)])
    world = World(g, 0.5, (0.0, 0.0), (2.25, 2.25, 0.0), name="box", artifacts=arts)
    cfg = SimConfig(crop_size=0, max_steps=60, random_start=True)
    actions = [np.stack([rng.uniform(0, 0.6, 4), rng.uniform(-1.25, 1.25, 4)], axis=1) for _ in range(80)]
    big = BatchSim([world], cfg, num_envs=4, seed=3)
    big.reset()
    ends = []
    cells = [world.cell_of(x.x, x.y) for x in arts]
    for a in actions:
        _, _, _, _, info = big.step(a)
        ends += [(i, info["episode"][i, FOUND]) for i in np.flatnonzero(info["done"])]
        # found exactly when its cell is in the searched layer (the reference: the plane itself)
        for i in range(4):
            searched = big.layer(i, "searched")
            assert (big.artifact_step[i] != NOT_FOUND).tolist() == [bool(searched[r, c]) for r, c in cells]
    for k in range(4):
        one = BatchSim([world], cfg, num_envs=1, seed=3, env_offset=k)
        one.reset()
        mine = []
        for a in actions:
            _, _, _, _, info = one.step(a[k : k + 1])
            mine += [info["episode"][0, FOUND]] if info["done"][0] else []
        assert mine == [f for i, f in ends if i == k]
        assert one.artifact_step[0].tolist() == big.artifact_step[k].tolist()
    assert big.artifacts_found.sum() + sum(f for _, f in ends) > 0  # something was found


def test_worlds_without_artifacts_never_call_the_detector(monkeypatch):
    # The step and reset kernels run the detector per env when told to (their last
    # argument): a bank without artifacts never tells them.
    told = []
    for name in ("step_envs", "reset_envs"):
        kernel = getattr(batch_mod.kernels, name)
        monkeypatch.setattr(batch_mod.kernels, name,
                            lambda *args, kernel=kernel, name=name: (told.append((name, args[-1])), kernel(*args))[1])
    sim = BatchSim([corridor_world(())], SimConfig(crop_size=0, max_steps=5), num_envs=2)
    sim.reset()
    drive(sim, 5)
    assert sim.artifact_step.shape == (2, 0) and sim.episode[:, FOUND].tolist() == [0.0, 0.0]
    assert ("reset_envs", False) in told and ("step_envs", False) in told
    assert {detect for _, detect in told} == {False}
    told.clear()
    sim = BatchSim([corridor_world((AHEAD,))], SimConfig(crop_size=0, max_steps=5), num_envs=2)
    sim.reset()
    drive(sim, 1)
    assert {detect for _, detect in told} == {True}


def test_frames_mark_found_and_missed_artifacts():
    from toolkit.sim.render import FOUND, MISSED, compose_frame, found_artifacts

    world = corridor_world((AHEAD, AT_START))
    searched = np.zeros(world.shape, bool)
    searched[13, 8] = True  # AT_START's cell
    assert found_artifacts(world, searched) == [False, True]
    img = np.flipud(compose_frame(world, searched, (20.0, 3.0, 0.0)))  # back to row 0 = lowest y
    assert tuple(img[13, 8]) == FOUND and tuple(img[12, 30]) == MISSED
    assert tuple(img[11, 8]) == MISSED  # the found one's dark rim, 1 m off its cell
