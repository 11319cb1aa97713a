"""Whether the free space joins tiles: per-tile cell masks and the robot-reachable
tests that the ``.dot`` check is built from."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from toolkit.worldgen.subt.raster import bbox_cells, paint
from toolkit.worldgen.subt.tile import PlacedTile

#: 4-connectivity, for every labelling of robot-reachable cells.
FOUR = ndimage.generate_binary_structure(2, 1)
#: Per tile: (cell bbox (r0, r1, c0, c1), own cells, body cells), masks local to the bbox.
Masks = tuple[tuple[int, int, int, int], np.ndarray, np.ndarray]


def tile_masks(tiles: Sequence[PlacedTile], origin: tuple[float, float], res: float, shape: tuple[int, int]) -> list[Masks]:
    """Per tile: its cell bbox (r0, r1, c0, c1), a bool mask of its own cells there (free
    rectangles and carves) and one of its body (free rectangles only)."""
    out = []
    for t in tiles:
        bb = bbox_cells(t.rects, origin, res, shape)
        own = np.zeros((max(bb[1] - bb[0], 0), max(bb[3] - bb[2], 0)), dtype=bool)
        body = np.zeros_like(own)
        for rect in t.free:
            paint(body, rect, origin, res, (bb[0], bb[2]))
        own |= body
        for rect in t.carves:
            paint(own, rect, origin, res, (bb[0], bb[2]))
        out.append((bb, own, body))
    return out


def body_pieces(fits: np.ndarray, m: Masks) -> int:
    """Robot-reachable pieces (4-connected, inside the tile's own cells) that hold the
    tile's body: 1 for a whole tile, 0 if the robot fits nowhere in it."""
    (r0, r1, c0, c1), own, body = m
    sub = fits[r0:r1, c0:c1]
    local, _ = ndimage.label(own & sub, structure=FOUR)
    ids = np.unique(local[body & sub])
    return int((ids > 0).sum())


def tiles_joined(fits: np.ndarray, ma: Masks, mb: Masks) -> bool:
    """Whether one 4-connected region of ``fits`` restricted to the union of the two
    tiles' own cells holds body cells of both."""
    (a0, a1, a2, a3), a_own, a_body = ma
    (b0, b1, b2, b3), b_own, b_body = mb
    r0, r1, c0, c1 = min(a0, b0), max(a1, b1), min(a2, b2), max(a3, b3)
    own = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    A = np.zeros_like(own)
    B = np.zeros_like(own)
    own[a0 - r0 : a1 - r0, a2 - c0 : a3 - c0] |= a_own
    own[b0 - r0 : b1 - r0, b2 - c0 : b3 - c0] |= b_own
    A[a0 - r0 : a1 - r0, a2 - c0 : a3 - c0] = a_body
    B[b0 - r0 : b1 - r0, b2 - c0 : b3 - c0] = b_body
    sub = fits[r0:r1, c0:c1]
    own &= sub
    A &= own
    B &= own
    if not (A.any() and B.any()):
        return False
    local, _ = ndimage.label(own, structure=FOUR)
    ia = np.unique(local[A])
    ib = np.unique(local[B])
    return bool(np.intersect1d(ia, ib).size)
