"""Rooms joined by doorways of a chosen width, at the resolution of real maps: the
worlds of the 'robot can go there' contract (doorways from 0.72 m, just over the
robot's 0.70 m, to 1.5 m)."""

import numpy as np

from toolkit.worldgen.world import World

#: (doorway width m, cell side m) of the contract: each width a whole number of cells,
#: and wide enough that some cell centre in it keeps the robot's 0.35 m from both
#: jambs (an odd count of cells centres one on the middle; an even count needs a
#: cell more), so the simulator's own reachability passes every doorway.
DOORS = ((0.72, 0.02), (0.75, 0.05), (0.8, 0.1), (0.9, 0.05), (1.0, 0.1), (1.2, 0.05), (1.5, 0.1))


def rooms_with_doors(width: float, res: float = 0.05, rooms: int = 3, room_m: float = 5.0, wall_m: float = 0.1,
                     shift: float = 0.0) -> World:
    """A row of ``rooms`` square rooms of ``room_m`` metres with walls ``wall_m`` thick
    (at least a cell), each joined to the next by a doorway ``width`` metres wide (its
    edges on cell edges where ``width`` is a multiple of ``res``), the doorways off
    centre by ``shift`` m; the start in the first room."""
    side = int(round(room_m / res))
    t = max(1, int(round(wall_m / res)))
    h, w = side + 2 * t, rooms * (side + t) + t
    grid = np.ones((h, w), np.uint8)
    for k in range(rooms):
        c0 = t + k * (side + t)
        grid[t:t + side, c0:c0 + side] = 0
    door = int(round(width / res))
    lo = (h - door) // 2 + int(round(shift / res))
    for k in range(1, rooms):
        c = k * (side + t)
        grid[lo:lo + door, c:c + t] = 0
    start = (t * res + room_m / 2, (h * res) / 2, 0.0)
    return World(grid, res, (0.0, 0.0), start, name=f"doors_{width:.2f}m_{res:g}", kind="urban")
