"""Worlds of a ``WorldBank`` packed into flat arrays the kernels index, held once for all
envs (worlds of different sizes side by side)."""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.sim.artifacts import ArtifactArrays, artifact_arrays
from toolkit.sim.bits import pack_plane, plane_words
from toolkit.sim.config import SimConfig
from toolkit.sim.searchable import searchable_area_m2
from toolkit.sim.state import Starts, WorldArrays
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.constants import START_MARGIN
from toolkit.worldgen.world import World, disc_fits


def random_start_cells(world: World, radius: float) -> np.ndarray:
    """Bool (H, W): cells reachable from the world's start by a robot of ``radius`` that
    also leave it ``START_MARGIN`` of room, as a world's own start must (all reachable
    cells if none does). A reachable cell may only just fit (the disc touching a wall,
    as at 0.35 m from one on 0.05 or 0.1 m cells), and rounding can make the simulator
    count that pose as a collision before the robot moves."""
    reach = world.reachable_for(radius)
    roomy = reach & disc_fits(world.grid, radius + START_MARGIN, world.resolution)
    return roomy if roomy.any() else reach


@dataclasses.dataclass
class WorldStore:
    """Flat, read-only arrays over the worlds of a bank (W worlds).

    Attributes:
        arrays: the grids and frames (``WorldArrays``).
        starts: start poses and the cells where random starts may go (``Starts``,
            see ``random_start_cells``).
        reachable_m2: float64 (W,) free area a robot of the config's radius and camera
            could search (the coverage denominator, ``toolkit.sim.searchable``).
        names: world names.
        artifacts: the artifacts' cells and types (``toolkit.sim.artifacts``).
    """

    arrays: WorldArrays
    starts: Starts
    reachable_m2: np.ndarray
    names: list[str]
    artifacts: ArtifactArrays

    # Shortcuts to the arrays most callers read.
    @property
    def grids(self) -> np.ndarray:
        return self.arrays.grids

    @property
    def offset(self) -> np.ndarray:
        return self.arrays.offset

    @property
    def rows(self) -> np.ndarray:
        return self.arrays.rows

    @property
    def cols(self) -> np.ndarray:
        return self.arrays.cols

    @property
    def res(self) -> np.ndarray:
        return self.arrays.res

    @property
    def origin(self) -> np.ndarray:
        return self.arrays.origin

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
        radius = config.robot_radius
        sizes = np.array([w.grid.size for w in worlds], dtype=np.int64)
        cells, counts = [], []
        for w in worlds:
            r, c = w.cell_of(*w.start[:2])
            if not disc_fits(w.grid, radius, w.resolution)[r, c]:
                raise AutosearchError(
                    f"world {w.name!r}: its start pose leaves no room for a robot of radius {radius} m"
                )
            flat = np.flatnonzero(random_start_cells(w, radius)).astype(np.int64)
            cells.append(flat)
            counts.append(flat.size)
        arrays = WorldArrays(
            grids=np.concatenate([w.grid.ravel() for w in worlds]).astype(np.uint8),
            offset=np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64),
            rows=np.array([w.shape[0] for w in worlds], dtype=np.int64),
            cols=np.array([w.shape[1] for w in worlds], dtype=np.int64),
            res=np.array([w.resolution for w in worlds], dtype=np.float64),
            origin=np.array([w.origin for w in worlds], dtype=np.float64).reshape(-1, 2),
            walls=np.concatenate([pack_plane(w.grid) for w in worlds]),
            walls_offset=np.concatenate([[0], np.cumsum([plane_words(*w.shape) for w in worlds])[:-1]]).astype(np.int64),
        )
        starts = Starts(
            pose=np.array([w.start for w in worlds], dtype=np.float64).reshape(-1, 3),
            cells=np.concatenate(cells),
            offset=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        )
        reach = np.array([searchable_area_m2(w, radius, config.camera_range) for w in worlds], dtype=np.float64)
        return cls(arrays=arrays, starts=starts, reachable_m2=reach, names=[w.name for w in worlds],
                   artifacts=artifact_arrays(worlds))
