"""Worlds of a ``WorldBank`` packed into flat arrays the kernels index, held once for all
envs (worlds of different sizes side by side)."""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.sim.bits import plane_words
from toolkit.sim.config import SimConfig
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World, disc_fits


@dataclasses.dataclass
class WorldStore:
    """Flat, read-only arrays over the worlds of a bank.

    Attributes (W = number of worlds):
        grids: uint8 (sum of H*W,) ground truth of every world, row-major, back to back.
        offset: int64 (W,) start of each world in ``grids``.
        rows, cols: int64 (W,) grid shape per world.
        res: float64 (W,) metres per cell.
        origin: float64 (W, 2) lower-left corner (x, y).
        start: float64 (W, 3) start pose (x, y, yaw).
        reachable_m2: float64 (W,) reachable free area (coverage denominator).
        start_cells: int64 flat cell indices where a random start may be placed
            (reachable by the robot disc); world w's are
            ``start_cells[start_offset[w]:start_offset[w + 1]]``.
        start_offset: int64 (W + 1,).
    """

    grids: np.ndarray
    offset: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    res: np.ndarray
    origin: np.ndarray
    start: np.ndarray
    reachable_m2: np.ndarray
    start_cells: np.ndarray
    start_offset: np.ndarray
    names: list[str]

    @property
    def max_words(self) -> int:
        """uint64 words of the largest world's tile plane: the per-env layer size."""
        return max(plane_words(int(r), int(c)) for r, c in zip(self.rows, self.cols))

    def __len__(self) -> int:
        return len(self.names)

    @classmethod
    def from_worlds(cls, worlds: WorldBank | list[World], config: SimConfig) -> WorldStore:
        worlds = list(worlds)
        if not worlds:
            raise AutosearchError("the world bank is empty: give a bank with at least one world")
        sizes = np.array([w.grid.size for w in worlds], dtype=np.int64)
        offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        cells, counts = [], []
        for w in worlds:
            fits = w.reachable & disc_fits(w.grid, config.robot_radius, w.resolution)
            if not fits.any():
                raise AutosearchError(f"world {w.name!r} is too small for a robot of radius {config.robot_radius} m")
            r, c = w.cell_of(*w.start[:2])
            if not disc_fits(w.grid, config.robot_radius, w.resolution)[r, c]:
                raise AutosearchError(
                    f"world {w.name!r}: its start pose leaves no room for a robot of radius {config.robot_radius} m"
                )
            flat = np.flatnonzero(fits).astype(np.int64)
            cells.append(flat)
            counts.append(flat.size)
        return cls(
            grids=np.concatenate([w.grid.ravel() for w in worlds]).astype(np.uint8),
            offset=offset,
            rows=np.array([w.shape[0] for w in worlds], dtype=np.int64),
            cols=np.array([w.shape[1] for w in worlds], dtype=np.int64),
            res=np.array([w.resolution for w in worlds], dtype=np.float64),
            origin=np.array([w.origin for w in worlds], dtype=np.float64),
            start=np.array([w.start for w in worlds], dtype=np.float64),
            reachable_m2=np.array([w.reachable_area_m2 for w in worlds], dtype=np.float64),
            start_cells=np.concatenate(cells),
            start_offset=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
            names=[w.name for w in worlds],
        )
