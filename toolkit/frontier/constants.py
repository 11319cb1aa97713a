"""Codes and units shared by the frontier planners' kernels."""

#: Candidate kinds (the frontier tests and utilities): camera frontier (CFE) and map
#: frontier (MFE). Also the index of each in per-method arrays.
CAMERA = 0
MAP = 1

#: Planning modes: on the robot's own map (what its LiDAR and camera sensed), or on the
#: ground truth (the oracles).
ROBOT_MAP = 0
GROUND_TRUTH = 1

#: Path costs are integers in hundredths of a cell: 100 along an axis, 141 diagonally
#: (sqrt 2 to 0.03 %), so a ring of buckets can replace the heap (Dial's algorithm).
ORTH = 100
DIAG = 141

#: Components of a block's traversable cells kept as graph nodes (``blocks``); join
#: masks between two blocks are MAX_COMPONENTS² bits (uint16).
MAX_COMPONENTS = 4

#: Inflation-cost table steps per cell of clearance (``costmap.cost_table``).
Q_STEPS = 16
