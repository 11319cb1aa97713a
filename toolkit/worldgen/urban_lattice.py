"""The layout lattice of the urban generator (:mod:`toolkit.worldgen.urban`): the unit
every wall, room and door edge lies on, the wall thicknesses and clearances in units, and
the rectangle type the site and building plans are drawn in.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Layout lattice, metres: every wall, room and door edge lies on multiples of it.
UNIT_M = 0.5
WALL = 1  # inner wall thickness, units (0.5 m)
OUTER_WALL = 2  # outer wall thickness, units (1 m)
SITE_BORDER = 4  # solid border of the site, units (2 m)
RING = 3  # furniture keeps this far from walls, units (1.5 m)

Rect = tuple[int, int, int, int]  # (x0, y0, x1, y1) in units, half-open


def units(metres: float) -> int:
    return int(round(metres / UNIT_M))


def bsp_split(rng: np.random.Generator, root: Rect, side_min: int, side_max: int, gap: int,
              on_cut: Callable[[str, int, Rect], None] | None = None) -> list[Rect]:
    """Binary space partition of ``root`` (units): a piece whose longest side is under
    ``2 side_min + gap`` is a leaf, one no longer than ``side_max`` is a leaf with
    probability 1/2, any other is cut across its longest side at a random offset,
    leaving ``gap`` units between the halves (a street, a wall). ``on_cut(axis, at,
    piece)`` sees each cut: axis ``"v"`` (at an x) or ``"h"`` (at a y). The site's
    lots and a building's rooms both come from here, so one stream gives one layout."""
    leaves: list[Rect] = []
    stack = [root]
    while stack:
        x0, y0, x1, y1 = piece = stack.pop()
        w, h = x1 - x0, y1 - y0
        longest = max(w, h)
        if longest < 2 * side_min + gap or (longest <= side_max and rng.random() < 0.5):
            leaves.append(piece)
            continue
        s = int(rng.integers(side_min, longest - side_min - gap + 1))
        if w >= h:
            if on_cut is not None:
                on_cut("v", x0 + s, piece)
            stack += [(x0 + s + gap, y0, x1, y1), (x0, y0, x0 + s, y1)]
        else:
            if on_cut is not None:
                on_cut("h", y0 + s, piece)
            stack += [(x0, y0 + s + gap, x1, y1), (x0, y0, x1, y0 + s)]
    return leaves


__all__ = ["OUTER_WALL", "RING", "SITE_BORDER", "UNIT_M", "WALL", "Rect", "bsp_split", "units"]
