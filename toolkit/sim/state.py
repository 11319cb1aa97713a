"""Groups of arrays the kernels take, as named tuples (numba compiles attribute access
on them to plain loads): the worlds, the per-env state, the per-env bit planes and the
per-step outputs. Batch axis first; N envs, W worlds."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class WorldArrays(NamedTuple):
    """Every world of a bank in flat read-only arrays (see ``WorldStore``)."""

    grids: np.ndarray
    """uint8 (sum of H*W,): ground truth of every world, row-major, back to back."""
    offset: np.ndarray
    """int64 (W,): start of each world in ``grids``."""
    rows: np.ndarray
    """int64 (W,)."""
    cols: np.ndarray
    """int64 (W,)."""
    res: np.ndarray
    """float64 (W,): metres per cell."""
    origin: np.ndarray
    """float64 (W, 2): lower-left corner (x, y)."""
    walls: np.ndarray
    """uint64: the ground truth again as tile planes (``bits``), world w's from
    ``walls_offset[w]``: a LiDAR ray finds the wall bit in the word whose known bit it
    sets, and 8 x 8 cells share a word where a row-major grid gives each row its own
    cache line."""
    walls_offset: np.ndarray
    """int64 (W,)."""


class Starts(NamedTuple):
    """Start poses of the worlds."""

    pose: np.ndarray
    """float64 (W, 3): each world's start (x, y, yaw)."""
    cells: np.ndarray
    """int64: flat cells where a random start may go; world w's are
    ``cells[offset[w]:offset[w + 1]]``."""
    offset: np.ndarray
    """int64 (W + 1,)."""


class EnvState(NamedTuple):
    """Per-env state, written in place by the kernels."""

    world: np.ndarray
    """int64 (N,): world index."""
    pose: np.ndarray
    """float64 (N, 3): x, y (m), yaw (rad)."""
    t: np.ndarray
    """int64 (N,): the episode's step counter (from ``t_start``)."""
    t_start: np.ndarray
    """int64 (N,): the step the episode began at (0 unless staggered)."""
    searched_cells: np.ndarray
    """int64 (N,): cells searched this episode."""
    path_m: np.ndarray
    """float64 (N,): distance driven this episode."""
    rng: np.ndarray
    """uint64 (N,): SplitMix64 state of each env's random stream."""
    active: np.ndarray
    """bool (N,): envs that step; the others are left untouched (idle slots)."""


class Planes(NamedTuple):
    """Per-env bit planes, uint64 (N, words) each (see ``bits``), and the box of cells
    the sensors may have marked in them since the env's last reset."""

    known: np.ndarray
    occupied: np.ndarray
    searched: np.ndarray
    touched: np.ndarray
    """int64 (N, 4): a reset clears only these tiles, so whoever writes a plane by hand
    must widen the box too (``bits.widen_box``)."""


class StepOut(NamedTuple):
    """What a step writes per env."""

    reward: np.ndarray
    """float32 (N,)."""
    terminated: np.ndarray
    """bool (N,): collision."""
    truncated: np.ndarray
    """bool (N,): step limit."""
    done: np.ndarray
    """bool (N,): either."""
    episode: np.ndarray
    """float64 (N, 9): finished episodes' ``EPISODE_FIELDS`` (the kernels write the
    first eight; ``BatchSim`` adds the artifacts found)."""


class Crops(NamedTuple):
    """What the crop observations read (SimConfig's crop settings) and where they go
    (``kernels.observe``)."""

    size: int
    """Crop side in crop cells (0: no crops, only the elapsed time)."""
    resolution: float
    """Metres per crop cell at scale 1."""
    scales: np.ndarray
    """int64 (K,): scale factors."""
    pooled: bool
    """A coarse crop cell reads the block of world cells it spans."""
    map_value: np.ndarray
    """float32 (3,): observation value of unknown, free, occupied."""
    max_steps: int
    """Steps per episode (the elapsed-time fraction's denominator)."""
    map: np.ndarray
    """float32 (N, K, S, S): map crops, written."""
    searched: np.ndarray
    """float32 (N, K, S, S): searched crops, written."""
    time: np.ndarray
    """float32 (N, 1): elapsed-time fraction, written."""
    cells: np.ndarray
    """uint64 (threads, 2, S): each numba thread's scratch for a crop row's cells."""
