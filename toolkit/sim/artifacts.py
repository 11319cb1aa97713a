"""Artifacts found by the camera, the SubT Challenge's score beside the searched area.

An artifact counts as found the first time its cell is searched: within camera range,
inside the field of view and in line of sight, exactly the camera's own test. So
``detect_env`` reads each artifact's bit in the env's searched plane after the camera
has run (the step and reset kernels call it after every step and every reset) and
leaves the camera kernel alone. Only artifacts within camera range of the robot (plus
``RANGE_MARGIN_CELLS``) are tested: a cell can only become searched in view of the
current pose, and the test reads the env's searched plane, which for thousands of envs lives in main memory (one cache miss
per artifact would cost about 1 % of a step at 4096 envs; the distance test reads only
the pose and the small artifact arrays). A bank without artifacts costs nothing at all
(the kernels are then told not to call it).

Per world, ``ArtifactArrays`` holds the cells of its artifacts; per env, the simulator
holds the step of first sighting of each artifact of its current world (``NOT_FOUND``
until then), how many it has found this episode and how many it found this step.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit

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


class Sightings(NamedTuple):
    """Per-env artifact sightings (N envs, K = most artifacts of a world), written by the
    step and reset kernels."""

    step: np.ndarray
    """int32 (N, K): step at which the env first saw each artifact of its world,
    ``NOT_FOUND`` until then."""
    found: np.ndarray
    """int64 (N,): artifacts found this episode."""
    new: np.ndarray
    """int64 (N,): artifacts found by the last step."""


@njit(cache=True)
def detect_env(i, env, ws, camera_range, searched, arts, seen):
    """Mark each artifact of env i's world whose cell is searched and was not found
    before with the env's step ``env.t[i]``, add them to ``seen.found[i]`` and return
    their number. Only artifacts within ``camera_range`` (metres) plus
    ``RANGE_MARGIN_CELLS`` of the pose are tested (the rest cannot have been searched
    since the last call).

    Args: ``env`` and ``ws`` the simulator's ``EnvState`` and ``WorldArrays`` (world,
    t, pose; origin, res, cols); ``searched`` uint64 (N, words) searched planes;
    ``arts`` the bank's ``ArtifactArrays``; ``seen`` the ``Sightings``.
    """
    w = env.world[i]
    tcols = (ws.cols[w] + 7) >> 3
    base = arts.offset[w]
    row = arts.row
    col = arts.col
    first_step = seen.step
    gx = (env.pose[i, 0] - ws.origin[w, 0]) / ws.res[w]
    gy = (env.pose[i, 1] - ws.origin[w, 1]) / ws.res[w]
    reach = camera_range / ws.res[w] + RANGE_MARGIN_CELLS
    reach2 = reach * reach
    k = 0
    for j in range(arts.offset[w + 1] - base):
        if first_step[i, j] == NOT_FOUND:
            dx = col[base + j] + 0.5 - gx
            dy = row[base + j] + 0.5 - gy
            if dx * dx + dy * dy > reach2:
                continue
            word, bit = tile_index(row[base + j], col[base + j], tcols)
            if searched[i, word] & bit:
                first_step[i, j] = env.t[i]
                k += 1
    seen.found[i] += k
    return k


@njit(cache=True)
def begin_sightings(i, env, ws, camera_range, searched, arts, seen):
    """Env i has begun an episode: nothing found yet but what its first view shows
    (counted in ``seen.found[i]``, not as new: the area seen at a reset earns no
    reward either)."""
    seen.step[i, :] = NOT_FOUND
    seen.found[i] = 0
    detect_env(i, env, ws, camera_range, searched, arts, seen)
