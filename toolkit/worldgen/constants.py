"""Cell codes, robot size and limits shared by every world source.

Axis order, once for the whole project: ``grid[row, col]``, row <-> y, col <-> x, row 0
is the lowest y. Cell (r, c) has its centre at
``(origin_x + (c + 0.5) * res, origin_y + (r + 0.5) * res)``.
"""

import numpy as np

#: Ground-truth cell codes. uint8 because grids of 600 x 600 cells and banks of many
#: worlds must stay small in memory and on disk; two values need no more.
FREE = np.uint8(0)
OCCUPIED = np.uint8(1)
GRID_DTYPE = np.uint8

#: Default grid resolution of the paper's maps (m per cell).
DEFAULT_RESOLUTION = 0.5

#: Robot radius of the paper (0.70 m diameter), metres.
ROBOT_RADIUS = 0.35

#: Extra clearance a start pose must have beyond the robot radius, metres: the robot
#: must be able to turn and take a first step without touching a wall.
START_MARGIN = 0.15

#: Largest grid a world may have, in cells per side (300 m at 0.05 m would be 6000:
#: such maps must be resampled). Checked before any allocation.
MAX_GRID_CELLS_PER_SIDE = 4096

#: Largest source image an importer reads, in pixels (refused before decoding).
MAX_IMAGE_PIXELS = 64_000_000

#: Resolutions a world may have, metres per cell: below a millimetre the robot disc's
#: footprint alone has millions of cells; above 100 m a cell is larger than any robot.
MIN_RESOLUTION = 1e-3
MAX_RESOLUTION = 100.0

#: Largest coordinate of an origin or start, metres (beyond it float32 poses lose the
#: centimetres that a cell needs, and sums such as origin + width may overflow).
MAX_COORDINATE = 1e9

#: World names: at most this many characters, none of them control characters (names
#: are printed in tables, progress bars and file listings).
MAX_NAME_LENGTH = 200
