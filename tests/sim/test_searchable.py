"""The coverage denominator (``toolkit.sim.searchable``) on hand-made grids."""

import numpy as np
import pytest

from tests.frontier.test_policy import episode
from toolkit.sim.config import SimConfig
from toolkit.sim.searchable import nearest_region, searchable_free
from toolkit.sim.worldstore import WorldStore
from toolkit.worldgen.world import World, disc_fits


def two_rooms() -> World:
    """0.5 m cells: room one rows 1..7, cols 1..6 (42 free cells), a 1.0 m door (rows
    3, 4 of wall col 7), room two rows 1..7, cols 8..19 (84); start in room one."""
    g = np.ones((9, 21), np.uint8)
    g[1:8, 1:7] = 0
    g[1:8, 8:20] = 0
    g[3:5, 7] = 0
    return World(g, 0.5, (0.0, 0.0), (1.75, 1.75, 0.0), name="two_rooms")


def test_a_door_too_narrow_at_coarse_cells_does_not_join_the_rooms():
    # Regression (explorebench/room_with_corner at 0.5 m: 285 m² reported reachable, the
    # robot searched 59 m², every planner exhausted at coverage 0.2). No door cell centre
    # leaves the 0.35 m disc clear of the jambs 0.25 m away, so the rooms are two
    # regions, yet every free cell is 8-joined to room one: the old denominator, 128
    # cells. Each door cell is 1 step from (3, 6) or (4, 6) and from (3, 8) or (4, 8): a
    # tie, won by the start's region.
    w = two_rooms()
    assert np.count_nonzero(w.reachable_free) == 42 + 2 + 84
    own = nearest_region(w.grid == 0, disc_fits(w.grid, 0.35, 0.5), (3, 3))
    expect = np.zeros(w.shape, bool)
    expect[1:8, 1:7] = True
    expect[3:5, 7] = True
    assert np.array_equal(own, expect)
    # Room two counts where the camera (5 m) sees a cell centre from the edge of room
    # one's region: through the door, never past col 16 (col 6 + 10 cells).
    seen = searchable_free(w, 0.35, 5.0)
    assert np.array_equal(seen[:, :8], expect[:, :8])
    assert not seen[:, 17:].any() and seen[3:5, 8:17].all()
    assert np.count_nonzero(seen[:, 8:]) == 54
    store = WorldStore.from_worlds([w], SimConfig(crop_size=0))
    assert store.reachable_m2[0] == pytest.approx((42 + 2 + 54) * 0.25)


def test_camera_frontier_searches_what_it_can_reach():
    # The camera planner, stopped by the door, searches 71 cells (measured): coverage
    # 71 / 98 = 0.72, was 71 / 128 = 0.55; no more than the denominator, no collision.
    *_, term, cov = episode(two_rooms(), "camera-frontier", 0.5, 300)
    assert not term.any()
    assert 0.7 <= cov <= 1.0


def test_open_worlds_keep_every_joined_cell():
    # One room: every free cell is nearest the one region (the corners too).
    g = np.ones((8, 8), np.uint8)
    g[1:7, 1:7] = 0
    w = World(g, 0.5, (0.0, 0.0), (1.75, 1.75, 0.0), name="room")
    assert np.array_equal(searchable_free(w, 0.35, 5.0), g == 0)
