"""Codes, dtypes and action tables of the simulator.

Per-env layers are bit planes: one bit per cell, 8 x 8-cell tiles per uint64 word (see
``bits``). Three planes per env:

- ``known``: the LiDAR has seen the cell (free or occupied);
- ``occupied``: the LiDAR hit it (only meaningful where known);
- ``searched``: the camera has seen it (ground-truth free cells only).

Bits, not bytes: 4096 envs on 600 x 600-cell worlds need 3 x 45 kB each (553 MB), where
uint8 layers would need 4.4 GB.
"""

import numpy as np

#: Robot-map codes as observations and renderers see them.
MAP_UNKNOWN = 0
MAP_FREE = 1
MAP_OCCUPIED = 2
#: Value of each code in the float32 map-crop observation.
MAP_OBS_VALUE = np.array([0.0, 0.5, 1.0], dtype=np.float32)
#: Pooled searched crops (``SimConfig.crop_pooling``) hold the share of a block of cells
#: searched, rounded to steps of 1 / POOLED_LEVELS so that a dataset stores each one
#: exactly as a uint8 code.
POOLED_LEVELS = 200
#: Largest side of a pooled block, cells: a 32 x 32 block reads up to 25 tile words per
#: plane (5 x 5 where it is not aligned to the tiles).
MAX_POOL = 32

#: Columns of a finished episode's statistics (``BatchSim.episode``), written by the
#: step kernel.
EPISODE_FIELDS = ("searched_m2", "coverage", "duration_s", "path_m", "collisions", "search_speed", "world",
                  "start_step", "artifacts_found")

#: Pose and kinematics in float64: positions accumulate over 1000 steps of sub-steps
#: and float32 would drift by millimetres; observations are cast to float32.
POSE_DTYPE = np.float64
OBS_DTYPE = np.float32
PLANE_DTYPE = np.uint64

#: RobLearn's discrete action set: (linear m/s, angular rad/s).
DISCRETE_ACTIONS = np.array(
    [
        (0.3, 1.25),
        (0.3, -1.25),
        (0.4, 1.0),
        (0.4, -1.0),
        (0.5, 0.5),
        (0.5, -0.5),
        (0.6, 0.0),
    ],
    dtype=np.float64,
)
