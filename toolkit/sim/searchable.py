"""The coverage denominator: the free cells a robot's camera could search from where
the robot can go.

A world's ``reachable_free`` (every free cell 8-joined to the region the robot disc
reaches) leaks through a passage too narrow for the disc: at 0.5 m cells a 1.0 m door
has no cell centre the robot fits on, and the room behind it counted as reachable
(on explorebench/room_with_corner several times what the robot could search:
docs/results/2026-12-15-frontier-real-maps.md). Here a
cell of that set counts when it lies nearer (8-connected steps through free cells) to
the robot's region than to any other region where the disc fits, or when the camera
(any heading, its range) sees its centre from a cell on the edge of the robot's region:
the part of the space beyond a narrow door that can be seen through it.
"""

import numpy as np
from scipy import ndimage

from toolkit.sim.bits import pack_plane, plane_words, unpack_plane
from toolkit.sim.sensors import CAMERA_SLOPES, camera_sweep
from toolkit.worldgen.world import World, disc_fits

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = np.ones((3, 3), bool)


def nearest_region(free: np.ndarray, fits: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Bool (H, W): the ``free`` cells whose nearest 4-connected region of ``fits``,
    counting 8-connected steps through free cells, is the one holding cell ``start``
    (empty when ``fits`` does not hold it). All regions grow one step at a time; the
    start's is ranked highest so that it wins ties."""
    labels, n = ndimage.label(fits, structure=_FOUR)
    own = labels[start]
    if own == 0:
        return np.zeros_like(free)
    owner = np.where(labels == own, n + 1, labels)
    while True:
        grown = ndimage.grey_dilation(owner, footprint=_EIGHT, mode="constant", cval=0)
        new = free & (owner == 0) & (grown > 0)
        if not new.any():
            return free & (owner == n + 1)
        owner[new] = grown[new]


def searchable_free(world: World, radius: float, camera_range: float) -> np.ndarray:
    """Bool (H, W): the free cells counted as searchable by a robot of ``radius`` with a
    camera of ``camera_range`` metres (see the module doc)."""
    reach = world.reachable_for(radius)
    joined = world.reachable_free_for(radius)
    own = joined & nearest_region(world.grid == 0, disc_fits(world.grid, radius, world.resolution),
                                  world.cell_of(world.start[0], world.start[1]))
    beyond = joined & ~own
    if not beyond.any():
        return own
    rows, cols = world.shape
    k = camera_range / world.resolution
    near = ndimage.distance_transform_edt(~beyond) <= k  # edge cells in range of a cell beyond
    edge = reach & ~ndimage.binary_erosion(reach, structure=_FOUR, border_value=0) & near
    walls = pack_plane(world.grid)
    seen = np.zeros(plane_words(rows, cols), np.uint64)
    tcols = (cols + 7) >> 3
    slopes = np.empty((2, 2, CAMERA_SLOPES))
    for r, c in zip(*np.nonzero(edge)):
        camera_sweep(walls, 0, rows, cols, tcols, c + 0.5, r + 0.5, 0.0, camera_range / world.resolution, -1.0, seen,
                     slopes)
    return own | (beyond & unpack_plane(seen, rows, cols))


def searchable_area_m2(world: World, radius: float, camera_range: float) -> float:
    """Area of ``searchable_free``, m²: coverage = searched area / this."""
    return float(np.count_nonzero(searchable_free(world, radius, camera_range))) * world.cell_area
