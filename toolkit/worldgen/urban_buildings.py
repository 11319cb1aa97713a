"""Building interiors of the urban generator (:mod:`toolkit.worldgen.urban`, step 2 and
the furniture of step 4 of its layout): a spine corridor and cross corridors, blocks of
rooms (binary space partition) or halls with pillars, doorways that join every room to a
corridor, U-shaped stairwells at the building's ends, and clutter. All in lattice units
(:mod:`toolkit.worldgen.urban_lattice`).
"""

from __future__ import annotations

import numpy as np

from toolkit.worldgen.urban_knobs import UrbanKnobs
from toolkit.worldgen.urban_lattice import OUTER_WALL, RING, UNIT_M, WALL, Rect, bsp_split, units


class Building:
    """Interior of one building, drawn in a local frame whose x is the long axis.

    Local (x, y) maps to the world as (ox + x, oy + y), or (ox + y, oy + x) when
    ``swap`` (a building taller than wide); ``openings`` reports world-frame sides.
    """

    def __init__(self, outer: Rect, gen: UrbanKnobs, rng: np.random.Generator) -> None:
        self.outer = outer
        x0, y0, x1, y1 = outer
        ix0, iy0, ix1, iy1 = x0 + OUTER_WALL, y0 + OUTER_WALL, x1 - OUTER_WALL, y1 - OUTER_WALL
        self.ox, self.oy = ix0, iy0
        self.swap = (iy1 - iy0) > (ix1 - ix0)
        self.lx, self.ly = (iy1 - iy0, ix1 - ix0) if self.swap else (ix1 - ix0, iy1 - iy0)
        self.gen, self.rng = gen, rng
        self.cw = max(units(gen.corridor_width_m), 3)
        self.dw = units(gen.door_width_m)
        # Rooms at least two doorways and a wall long, so neighbouring rooms always
        # share a doorway's span of wall.
        self.rmin = max(units(gen.room_min_m), 2 * self.dw + WALL)
        self.rmax = max(units(gen.room_max_m), 2 * self.rmin + WALL)
        self.rooms: list[tuple[Rect, str]] = []  # local
        self.doors: list[tuple[Rect, int]] = []  # local, axis along which the width runs
        self.solids: list[Rect] = []  # local
        self._layout()

    # -- local geometry -------------------------------------------------------
    def _layout(self) -> None:
        lx, ly, cw, rmin = self.lx, self.ly, self.cw, self.rmin
        rng = self.rng
        bands: list[tuple[int, int, str]] = []  # (y0, y1, side of the band facing the spine)
        if ly >= 2 * rmin + cw + 2 * WALL:
            mid = (ly - cw) // 2
            slack = min(mid - rmin - WALL, ly - cw - rmin - WALL - mid)
            yc = mid + int(rng.integers(-slack // 3, slack // 3 + 1)) if slack > 0 else mid
            self.rooms.append(((0, yc, lx, yc + cw), "corridor"))
            bands = [(0, yc - WALL, "N"), (yc + cw + WALL, ly, "S")]
        elif ly >= rmin + cw + WALL:
            if rng.random() < 0.5:
                self.rooms.append(((0, 0, lx, cw), "corridor"))
                bands = [(cw + WALL, ly, "S")]
            else:
                self.rooms.append(((0, ly - cw, lx, ly), "corridor"))
                bands = [(0, ly - cw - WALL, "N")]
        else:
            self.rooms.append(((0, 0, lx, ly), "hall"))
            return
        # Cross corridors, evenly spaced with jitter, leaving blocks of at least rmin.
        spacing = units(self.gen.cross_corridor_spacing_m)
        k = max(int(round(lx / spacing)) - 1, 0)
        cuts: list[int] = []
        for i in range(k):
            xc = int(round((i + 1) * lx / (k + 1) - cw / 2 + rng.uniform(-0.15, 0.15) * spacing))
            lo = (cuts[-1] + cw + WALL if cuts else 0) + rmin + WALL
            if lo <= xc <= lx - rmin - WALL - cw:
                cuts.append(xc)
                self.rooms.append(((xc, 0, xc + cw, ly), "corridor"))
        edges = [0] + [c + cw + WALL for c in cuts]
        ends = [c - WALL for c in cuts] + [lx]
        for bx0, bx1 in zip(edges, ends):
            for by0, by1, spine_side in bands:
                sides = [spine_side]
                if bx0 > 0:
                    sides.append("W")
                if bx1 < lx:
                    sides.append("E")
                self._block((bx0, by0, bx1, by1), sides, at_west=bx0 == 0, at_east=bx1 == lx)

    def _door(self, side: str, block: Rect, lo: int, hi: int) -> None:
        """A doorway in the wall beyond ``block``'s ``side``, starting in [lo, hi - dw]."""
        x0, y0, x1, y1 = block
        d = int(self.rng.integers(lo, max(hi - self.dw, lo) + 1))
        if side == "N":
            self.doors.append(((d, y1, d + self.dw, y1 + WALL), 0))
        elif side == "S":
            self.doors.append(((d, y0 - WALL, d + self.dw, y0), 0))
        elif side == "E":
            self.doors.append(((x1, d, x1 + WALL, d + self.dw), 1))
        else:
            self.doors.append(((x0 - WALL, d, x0, d + self.dw), 1))

    def _block(self, block: Rect, sides: list[str], at_west: bool, at_east: bool) -> None:
        rng, dw = self.rng, self.dw
        whole = block
        x0, y0, x1, y1 = block
        spine = sides[0]
        # Stairwell: a strip at the building's end, a divider wall from the spine side
        # leaving a U-shaped dead end; its one doorway opens from the spine.
        sw = max(10, 2 * dw + WALL + 2)
        extra: list[Rect] = []  # a room behind the stairwell, if the block is deep
        stair_fits = x1 - x0 >= sw + WALL + self.rmin
        if (at_west or at_east) and stair_fits and rng.random() < self.gen.stairwell_probability:
            if at_west:
                sx0, block = x0, (x0 + sw + WALL, y0, x1, y1)
            else:
                sx0, block = x1 - sw, (x0, y0, x1 - sw - WALL, y1)
            depth = y1 - y0
            sd = 14 if depth - 14 - WALL >= self.rmin else depth  # 7 m deep
            if spine == "N":
                stair = (sx0, y1 - sd, sx0 + sw, y1)
                if sd < depth:
                    extra.append((sx0, y0, sx0 + sw, y1 - sd - WALL))
            else:
                stair = (sx0, y0, sx0 + sw, y0 + sd)
                if sd < depth:
                    extra.append((sx0, y0 + sd + WALL, sx0 + sw, y1))
            self.rooms.append((stair, "stairwell"))
            lane = (sw - WALL) // 2
            self._door(spine, stair, sx0 + (lane - dw) // 2, sx0 + (lane - dw) // 2 + dw)
            if sd >= 10:
                length = sd - 4
                if spine == "N":
                    self.solids.append((sx0 + lane, y1 - length, sx0 + lane + WALL, y1))
                else:
                    self.solids.append((sx0 + lane, y0, sx0 + lane + WALL, y0 + length))
            x0, y0, x1, y1 = block
        w, h = x1 - x0, y1 - y0
        if rng.random() < self.gen.hall_probability or min(w, h) < self.rmin:
            self.rooms.append((block, "hall"))
            for side in sides:
                lo, hi = (x0, x1) if side in "NS" else (y0, y1)
                for _ in range(1 + int(hi - lo >= 4 * dw)):
                    self._door(side, block, lo, hi)
            self._pillars(block)
            self._furnish(block)
            leaves = [block]
        else:
            leaves = self._bsp(block)
            for leaf in leaves:
                self.rooms.append((leaf, "room"))
                self._furnish(leaf)
        for leaf in extra:
            self.rooms.append((leaf, "room"))
            self._furnish(leaf)
        self._room_doors(leaves + extra, whole, sides)

    def _leaf_door(self, leaf: Rect, side: str) -> None:
        lo, hi = (leaf[0], leaf[2]) if side in "NS" else (leaf[1], leaf[3])
        self._door(side, leaf, lo, hi)

    def _bsp(self, block: Rect) -> list[Rect]:
        """Rooms of ``block``: recursive splits with a 0.5 m wall, every side in
        [room_min, room_max] where the block allows."""
        return bsp_split(self.rng, block, self.rmin, self.rmax, WALL)

    def _room_doors(self, leaves: list[Rect], block: Rect, sides: list[str]) -> None:
        """Doorways of a block's rooms: to a corridor with ``corridor_door_probability``
        (at least one per block), then between neighbouring rooms until every room is
        joined to a corridor (Kruskal over a union-find), plus extra doorways between
        already joined rooms with ``extra_door_probability`` (loops)."""
        rng, dw = self.rng, self.dw
        x0, y0, x1, y1 = block
        parent = list(range(len(leaves) + 1))  # last index: the corridors

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        corridor = len(leaves)
        candidates = []
        for i, (lx0, ly0, lx1, ly1) in enumerate(leaves):
            for side in sides:
                if {"N": ly1 == y1, "S": ly0 == y0, "E": lx1 == x1, "W": lx0 == x0}[side]:
                    candidates.append((i, side))
        for i, side in candidates:
            if rng.random() < self.gen.corridor_door_probability:
                self._leaf_door(leaves[i], side)
                parent[find(i)] = find(corridor)
        # Pairs of rooms across one inner wall with at least a doorway of common span.
        pairs = []
        for i, a in enumerate(leaves):
            for j, b in enumerate(leaves):
                if a[2] + WALL == b[0]:  # b east of a: wall x in [a.x1, b.x0)
                    lo, hi = max(a[1], b[1]), min(a[3], b[3])
                    if hi - lo >= dw:
                        pairs.append((i, j, 1, a[2], lo, hi))
                if a[3] + WALL == b[1]:  # b north of a
                    lo, hi = max(a[0], b[0]), min(a[2], b[2])
                    if hi - lo >= dw:
                        pairs.append((i, j, 0, a[3], lo, hi))
        for k in rng.permutation(len(pairs)):
            i, j, axis, c, lo, hi = pairs[int(k)]
            joined = find(i) == find(j)
            if joined and rng.random() >= self.gen.extra_door_probability:
                continue
            d = int(rng.integers(lo, hi - dw + 1))
            if axis == 1:
                self.doors.append(((c, d, c + WALL, d + dw), 1))
            else:
                self.doors.append(((d, c, d + dw, c + WALL), 0))
            parent[find(i)] = find(j)
        # Any group of rooms still cut off from the corridors gets a corridor doorway.
        for i, side in candidates:
            if find(i) != find(corridor):
                self._leaf_door(leaves[i], side)
                parent[find(i)] = find(corridor)

    def _pillars(self, hall: Rect) -> None:
        x0, y0, x1, y1 = hall
        if min(x1 - x0, y1 - y0) < 24:
            return
        step = int(self.rng.integers(12, 17))
        xs = np.arange(x0 + 5, x1 - 6, step)
        ys = np.arange(y0 + 5, y1 - 6, step)
        shift_x = (x1 - 6 - xs[-1]) // 2 if len(xs) else 0
        shift_y = (y1 - 6 - ys[-1]) // 2 if len(ys) else 0
        for py in ys:
            for px in xs:
                self.solids.append((int(px + shift_x), int(py + shift_y), int(px + shift_x) + 2, int(py + shift_y) + 2))

    def _furnish(self, room: Rect) -> None:
        density = self.gen.clutter_density
        if density <= 0:
            return
        x0, y0, x1, y1 = room[0] + RING, room[1] + RING, room[2] - RING, room[3] - RING
        if x1 - x0 < 1 or y1 - y0 < 1:
            return
        area_m2 = (room[2] - room[0]) * (room[3] - room[1]) * UNIT_M**2
        for _ in range(int(self.rng.poisson(density * area_m2 / 100.0))):
            a, b = int(self.rng.integers(2, 6)), int(self.rng.integers(1, 4))
            w, h = (a, b) if self.rng.random() < 0.5 else (b, a)
            w, h = min(w, x1 - x0), min(h, y1 - y0)
            px = int(self.rng.integers(x0, x1 - w + 1))
            py = int(self.rng.integers(y0, y1 - h + 1))
            self.solids.append((px, py, px + w, py + h))

    # -- to the world frame ---------------------------------------------------
    def to_world(self, r: Rect) -> Rect:
        x0, y0, x1, y1 = r
        if self.swap:
            return (self.ox + y0, self.oy + x0, self.ox + y1, self.oy + x1)
        return (self.ox + x0, self.oy + y0, self.ox + x1, self.oy + y1)

    def openings(self) -> list[tuple[str, int, int, bool]]:
        """Spans of free floor against each world-frame facade:
        (side, lo, hi, is_corridor), lo/hi along the facade in world units."""
        out = []
        for r, kind in self.rooms:
            if kind == "stairwell":
                continue
            x0, y0, x1, y1 = self.to_world(r)
            ix0, iy0 = self.outer[0] + OUTER_WALL, self.outer[1] + OUTER_WALL
            ix1, iy1 = self.outer[2] - OUTER_WALL, self.outer[3] - OUTER_WALL
            corr = kind == "corridor"
            if x0 == ix0:
                out.append(("W", y0, y1, corr))
            if x1 == ix1:
                out.append(("E", y0, y1, corr))
            if y0 == iy0:
                out.append(("S", x0, x1, corr))
            if y1 == iy1:
                out.append(("N", x0, x1, corr))
        return out


__all__ = ["Building"]
