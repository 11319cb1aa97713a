"""Artifacts found by the camera, the SubT Challenge's score beside the searched area.

An artifact counts as found the first time its cell is searched: within camera range,
inside the field of view and in line of sight, exactly the camera's own test. So
``detect`` reads each artifact's bit in the env's searched plane after the camera has
run (after every step and every reset) and leaves the camera kernel alone. Only
artifacts within camera range of the robot (plus ``RANGE_MARGIN_CELLS``) are tested:
a cell can only become searched in view of the current pose, and the test reads the
env's searched plane, which for thousands of envs lives in main memory (one cache miss
per artifact would cost about 1 % of a step at 4096 envs; the distance test reads only
the pose and the small artifact arrays). A bank without artifacts costs nothing at all
(``BatchSim`` then never calls it).

Per world, ``ArtifactArrays`` holds the cells of its artifacts; per env, the simulator
holds the step of first sighting of each artifact of its current world (``NOT_FOUND``
until then), how many it has found this episode and how many it found this step.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from toolkit.sim.bits import tile_index
from toolkit.worldgen.artifacts import ARTIFACT_TYPES
from toolkit.worldgen.world import World

#: ``first_step`` of an artifact not found yet in this episode.
NOT_FOUND = -1
#: Cells beyond the camera range still tested: more than a cell's half-diagonal, so a
#: camera that counts a cell by any part of it, not its centre, is still covered.
RANGE_MARGIN_CELLS = 1.5
#: dtype of ``first_step``: steps of an episode fit in int32, and 4096 envs x 40
#: artifacts then take 640 kB.
STEP_DTYPE = np.int32


class ArtifactArrays(NamedTuple):
    """The artifacts of every world of a bank, back to back (A in all)."""

    offset: np.ndarray
    """int64 (W + 1,): world w's artifacts are ``offset[w]:offset[w + 1]``, in the
    world's order."""
    row: np.ndarray
    """int64 (A,): grid row of each artifact's cell."""
    col: np.ndarray
    """int64 (A,): grid column."""
    type: np.ndarray
    """int64 (A,): index into ``ARTIFACT_TYPES``."""

    @property
    def counts(self) -> np.ndarray:
        """int64 (W,): artifacts per world."""
        return np.diff(self.offset)


def artifact_arrays(worlds: Sequence[World]) -> ArtifactArrays:
    """The ``ArtifactArrays`` of ``worlds`` (each artifact on a free cell, as ``World``
    guarantees)."""
    cells = [w.cell_of(a.x, a.y) for w in worlds for a in w.artifacts]
    counts = [len(w.artifacts) for w in worlds]
    return ArtifactArrays(
        offset=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        row=np.array([r for r, _ in cells], np.int64),
        col=np.array([c for _, c in cells], np.int64),
        type=np.array([ARTIFACT_TYPES.index(a.type) for w in worlds for a in w.artifacts], np.int64),
    )


@njit(parallel=True, cache=True)
def detect(mask, world, t, pose, origin, res, camera_range, searched, offset, row, col, cols, first_step, found,
           new):
    """For every env with ``mask`` set: mark each artifact of its world whose cell is
    searched and was not found before with the env's step ``t[i]``; add them to
    ``found[i]`` and set ``new[i]`` to their number (0 for envs not in ``mask``). Only
    artifacts within ``camera_range`` (metres) plus ``RANGE_MARGIN_CELLS`` of the pose
    are tested (the rest cannot have been searched since the last call).

    Args (N envs, W worlds, A artifacts, K = most artifacts of a world):
        mask: bool (N,). world: int64 (N,). t: int64 (N,) the episode's step.
        pose: float64 (N, 3). origin: float64 (W, 2). res: float64 (W,).
        searched: uint64 (N, words) searched planes. offset: int64 (W + 1,).
        row, col: int64 (A,) cells. cols: int64 (W,) grid columns per world.
        first_step: int32 (N, K), written. found, new: int64 (N,), written.
    """
    for i in prange(mask.shape[0]):
        if not mask[i]:
            new[i] = 0
            continue
        w = world[i]
        tcols = (cols[w] + 7) >> 3
        base = offset[w]
        gx = (pose[i, 0] - origin[w, 0]) / res[w]
        gy = (pose[i, 1] - origin[w, 1]) / res[w]
        reach = camera_range / res[w] + RANGE_MARGIN_CELLS
        reach2 = reach * reach
        k = 0
        for j in range(offset[w + 1] - base):
            if first_step[i, j] == NOT_FOUND:
                dx = col[base + j] + 0.5 - gx
                dy = row[base + j] + 0.5 - gy
                if dx * dx + dy * dy > reach2:
                    continue
                word, bit = tile_index(row[base + j], col[base + j], tcols)
                if searched[i, word] & bit:
                    first_step[i, j] = t[i]
                    k += 1
        new[i] = k
        found[i] += k
