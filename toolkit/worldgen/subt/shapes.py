"""Rectangles in the world frame, the only shape the importer draws."""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.worldgen.subt.constants import EPS


@dataclasses.dataclass(frozen=True)
class Rect:
    """A rectangle in the world frame: centre (cx, cy), unit first axis (ux, uy), half
    extents hu along the first axis and hv along the second (perpendicular) one."""

    cx: float
    cy: float
    ux: float
    uy: float
    hu: float
    hv: float

    def corners(self) -> np.ndarray:
        """float64 (4, 2) corner points."""
        u = np.array([self.ux, self.uy])
        v = np.array([-self.uy, self.ux])
        c = np.array([self.cx, self.cy])
        return np.stack([c + su * self.hu * u + sv * self.hv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


def box_rect(box: tuple[float, float, float, float], x: float, y: float, c: float, s: float) -> Rect | None:
    """Tile-frame box (xmin, xmax, ymin, ymax) placed at (x, y) with yaw (cos c, sin s)."""
    x0, x1, y0, y1 = box
    if x1 - x0 <= 2 * EPS or y1 - y0 <= 2 * EPS:
        return None
    mx, my = (x0 + x1) / 2, (y0 + y1) / 2
    return Rect(x + c * mx - s * my, y + s * mx + c * my, c, s, (x1 - x0) / 2, (y1 - y0) / 2)


def clip(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    return (max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3]))


def aabb(rect: Rect) -> tuple[float, float, float, float] | None:
    """(xmin, xmax, ymin, ymax) of a rectangle whose axes are the world's, else None."""
    if abs(rect.ux * rect.uy) > 1e-6:
        return None
    hx, hy = (rect.hu, rect.hv) if abs(rect.ux) > 0.5 else (rect.hv, rect.hu)
    return (rect.cx - hx, rect.cx + hx, rect.cy - hy, rect.cy + hy)
