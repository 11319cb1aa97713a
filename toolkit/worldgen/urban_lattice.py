"""The layout lattice of the urban generator (:mod:`toolkit.worldgen.urban`): the unit
every wall, room and door edge lies on, the wall thicknesses and clearances in units, and
the rectangle type the site and building plans are drawn in.
"""

from __future__ import annotations

#: Layout lattice, metres: every wall, room and door edge lies on multiples of it.
UNIT_M = 0.5
WALL = 1  # inner wall thickness, units (0.5 m)
OUTER_WALL = 2  # outer wall thickness, units (1 m)
SITE_BORDER = 4  # solid border of the site, units (2 m)
RING = 3  # furniture keeps this far from walls, units (1.5 m)

Rect = tuple[int, int, int, int]  # (x0, y0, x1, y1) in units, half-open


def units(metres: float) -> int:
    return int(round(metres / UNIT_M))


__all__ = ["OUTER_WALL", "RING", "SITE_BORDER", "UNIT_M", "WALL", "Rect", "units"]
