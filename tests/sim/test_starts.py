"""Random start cells (``WorldStore.starts``): every one a pose the simulator accepts."""

import numpy as np

from toolkit.sim.bits import pack_plane
from toolkit.sim.config import SimConfig
from toolkit.sim.geometry import disc_collides
from toolkit.sim.worldstore import WorldStore
from toolkit.worldgen.world import World


def _colliding_centres(world: World, cells: np.ndarray, radius: float) -> list[int]:
    """The flat cells among ``cells`` whose centre pose the simulator counts as a collision."""
    rows, cols = world.shape
    res = world.resolution
    ox, oy = world.origin
    walls = pack_plane(world.grid)
    bad = []
    for k in cells:
        r, c = divmod(int(k), cols)
        x, y = ox + (c + 0.5) * res, oy + (r + 0.5) * res  # as reset_envs places the robot
        if disc_collides(walls, 0, rows, cols, (x - ox) / res, (y - oy) / res, radius / res):
            bad.append(int(k))
    return bad


def test_random_starts_never_touch_a_wall():
    # Regression (explorebench/loop at 0.1 m: 1 collision in 16 episodes for every
    # planner, at the first step). 0.1 m cells, origin (-12.5, -12.5) m as that map's;
    # a wall fills cols 0..3. The centre of col 7 lies 3.5 cells = 0.35 m from the
    # wall's square: the disc touches it, so the cell is reachable (touching is not
    # overlapping), but (x - ox) / res rounds to 7.4999..., 3.4999... cells from the
    # wall, below 0.35 / 0.1 = 3.4999...96: the pose collides before the robot moves.
    grid = np.zeros((30, 30), np.uint8)
    grid[:, :4] = 1
    world = World(grid, 0.1, (-12.5, -12.5), (-11.0, -11.0, 0.0), name="wall")
    reach = np.flatnonzero(world.reachable_for(0.35))
    assert _colliding_centres(world, reach, 0.35)  # the trap exists on this grid
    store = WorldStore.from_worlds([world], SimConfig(random_start=True, crop_size=0))
    cells = store.starts.cells[store.starts.offset[0]:store.starts.offset[1]]
    assert cells.size > 0
    assert _colliding_centres(world, cells, 0.35) == []
    # They leave 0.15 m more, 0.5 m in all: col 8's centre lies 0.45 m from the wall
    # (col 9's 0.55 m), rows 4 and 25 and col 25 lie 0.45 m from the grid's edge.
    r, c = np.divmod(cells, 30)
    assert (c.min(), c.max(), r.min(), r.max()) == (9, 24, 5, 24)
    assert cells.size == 16 * 20
