"""Procedural urban worlds, like the SubT urban circuit: several buildings of rooms,
corridors, doorways, halls and stairwells, joined by outdoor passages.

Layout, in order:

1. The site (the square less a 2 m border) is split recursively into lots separated by
   ``street_gap_m`` strips of solid ground (binary space partition).
2. Lots are built, in random order, until the buildings cover ``building_coverage`` of
   the square. A building has 1 m outer walls and 0.5 m inner walls; a spine corridor
   runs along its long axis and cross corridors cut it every
   ``cross_corridor_spacing_m``. The blocks between corridors are halls (with pillars
   when large), or are split into rooms (binary space partition). A room on a corridor
   gets a doorway to it with ``corridor_door_probability``; doorways between
   neighbouring rooms then join every other room to a corridor (union-find), and extra
   ones between already joined rooms make loops. Blocks at the building's ends may hold
   a 7 m deep U-shaped stairwell off the spine: a dead end around a divider wall.
3. Each building gets one to ``entrances_max`` entrances on facades that face a street;
   a short passage leads from each to the outdoor passage that runs along the middle of
   the street. Only the street pieces that join the entrances are kept (shortest
   paths), plus random extra pieces that add loops and blind alleys.
4. Furniture (small solid rectangles) fills rooms and halls, at ``clutter_density``
   pieces per 100 m², never within 1.5 m of a wall, so every doorway and the ring along
   every wall stay free: the robot can reach every room.

Doorways are at least ``door_width_m`` (>= 1 m) wide, and at least as many cells as the
robot disc needs to pass (:func:`~toolkit.worldgen.procedural.passage_cells`: 3 cells,
1.5 m, at 0.5 m). The robot starts on the entrance passage of the building nearest the
world origin, facing the building.

Reachable area (the World's ``reachable_area_m2``) as a fraction of the square, measured
over seeds 0–23 x difficulty 0, 0.25, 0.5, 0.75, 1 with :meth:`UrbanGenerator.from_difficulty`
at 0.5 m:

    40 m: 28.3–41.2 %   100 m: 28.1–40.7 %   200 m: 27.1–35.8 %   300 m: 29.6–35.4 %

Every world of ``from_difficulty`` (40–300 m) lies in ``REACHABLE_FRACTION_RANGE``
(18–42 %): buildings are added until their footprint reaches ``building_coverage``
(30–34 %) without passing it by more than 15 %, and a layout outside the range is
redrawn from the next attempt's stream (at most ``MAX_ATTEMPTS``; not needed in the
measurement above).

Speed: about 0.05 s per 300 m world at 0.5 m, including the World's derived maps
(median of 16 on a 2-core machine).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from toolkit.worldgen.constants import DEFAULT_RESOLUTION
from toolkit.worldgen.procedural import (
    attempt_rng,
    check_between,
    check_difficulty,
    check_resolution,
    check_seed,
    check_size,
    check_unit,
    finalise,
    generate_in_range,
    grid_side,
    lerp,
    passage_cells,
)
from toolkit.worldgen.world import World

#: Accepted reachable area / size_m² of an urban world (worlds of ``from_difficulty``).
REACHABLE_FRACTION_RANGE = (0.18, 0.42)

#: Layout lattice, metres: every wall, room and door edge lies on multiples of it.
UNIT_M = 0.5
_WALL = 1  # inner wall thickness, units (0.5 m)
_OUTER_WALL = 2  # outer wall thickness, units (1 m)
_SITE_BORDER = 4  # solid border of the site, units (2 m)
_RING = 3  # furniture keeps this far from walls, units (1.5 m)

Rect = tuple[int, int, int, int]  # (x0, y0, x1, y1) in units, half-open


@dataclasses.dataclass(frozen=True)
class UrbanGenerator:
    """Knobs of an urban world; ``generate(seed)`` draws one (deterministic per seed)."""

    kind: ClassVar[str] = "urban"

    size_m: float = 300.0
    """Side of the square world, metres (40–300)."""
    resolution: float = DEFAULT_RESOLUTION
    """Metres per grid cell, in (0, 1]."""
    building_coverage: float = 0.3
    """Target fraction of the square covered by building footprints (0.05–0.6)."""
    lot_min_m: float = 28.0
    """Smallest side of a lot (a building and its setback), metres."""
    lot_max_m: float = 80.0
    """Largest side of a lot, metres; larger parts of the site are always split."""
    street_gap_m: float = 10.0
    """Width of the solid strip between lots, metres; an outdoor passage runs along its middle."""
    passage_width_m: float = 4.0
    """Width of outdoor passages and building entrances, metres (at most street_gap_m - 2)."""
    corridor_width_m: float = 3.0
    """Width of building corridors, metres (1.5–5)."""
    cross_corridor_spacing_m: float = 30.0
    """Distance between cross corridors along a building's spine corridor, metres."""
    room_min_m: float = 4.0
    """Smallest room side, metres (at least 3)."""
    room_max_m: float = 12.0
    """Largest room side before it is split, metres (at least 2 room_min_m + 0.5)."""
    door_width_m: float = 1.5
    """Doorway width, metres (at least 1; raised to the robot's passage width on coarse grids)."""
    extra_door_probability: float = 0.1
    """Probability of a second doorway in a wall between rooms (loops through rooms)."""
    corridor_door_probability: float = 0.5
    """Probability that a room on a corridor has a doorway to it (at least one per block)."""
    hall_probability: float = 0.15
    """Probability that a block is one open hall instead of rooms."""
    stairwell_probability: float = 0.3
    """Probability that a block at a building's end holds a U-shaped stairwell (a dead end)."""
    clutter_density: float = 0.0
    """Furniture pieces per 100 m² of room and hall floor."""
    entrances_max: int = 2
    """Most entrances per building (each beyond the first with probability 1/2)."""
    outdoor_loop_probability: float = 0.2
    """Probability of keeping each street piece not needed to join the entrances (loops
    and blind alleys outdoors)."""
    difficulty: float = 0.0
    """Difficulty label stored on the world ([0, 1]); ``from_difficulty`` sets it with the knobs."""

    def __post_init__(self) -> None:
        size = check_size(self.size_m)
        check_resolution(self.resolution, size)
        check_difficulty(self.difficulty)
        check_between("building_coverage", self.building_coverage, 0.05, 0.6, unit="")
        check_between("street_gap_m", self.street_gap_m, 4.0, 20.0)
        check_between("passage_width_m", self.passage_width_m, 2.0, self.street_gap_m - 2.0)
        check_between("corridor_width_m", self.corridor_width_m, 1.5, 5.0)
        check_between("room_min_m", self.room_min_m, 3.0, 20.0)
        check_between("room_max_m", self.room_max_m, 2 * self.room_min_m + UNIT_M, 60.0)
        check_between("door_width_m", self.door_width_m, 1.0, (self.room_min_m - UNIT_M) / 2)
        check_between("lot_min_m", self.lot_min_m, 12.0, size)
        check_between("lot_max_m", self.lot_max_m, self.lot_min_m, 2 * size)
        check_between("cross_corridor_spacing_m", self.cross_corridor_spacing_m, 10.0, 500.0)
        for name in (
            "extra_door_probability", "corridor_door_probability", "hall_probability",
            "stairwell_probability", "outdoor_loop_probability",
        ):
            check_unit(name, getattr(self, name))
        check_between("clutter_density", self.clutter_density, 0.0, 20.0, unit="per 100 m²")
        check_between("entrances_max", self.entrances_max, 1, 4, unit="")

    # --- construction ------------------------------------------------------------
    @classmethod
    def from_difficulty(
        cls, difficulty: float, size_m: float, resolution: float = DEFAULT_RESOLUTION
    ) -> "UrbanGenerator":
        """Knobs for ``difficulty`` in [0, 1] on a square of ``size_m`` metres.

        Harder means narrower corridors (3.5 → 2 m) and doorways (2 → 1.5 m), smaller and
        so more rooms (sides 5–14 m → 3.5–9 m: more branching), more extra doorways
        (0.05 → 0.35) and entrances (1 → 3) and outdoor loops (0.05 → 0.4), more stairwell
        dead ends (0.1 → 0.6), fewer open halls (0.3 → 0.1) and more furniture
        (0 → 5 pieces per 100 m²). Lots and streets scale with the size (lots 14–36 m to
        30–90 m, streets 6–10 m).
        """
        d = check_difficulty(difficulty)
        size = check_size(size_m)
        check_resolution(resolution, size)
        street = float(np.clip(0.04 * size, 6.0, 10.0))
        return cls(
            size_m=size,
            resolution=float(resolution),
            building_coverage=round(lerp(0.3, 0.34, d), 3),
            lot_min_m=round(float(np.clip(0.2 * size, 14.0, 36.0)), 3),
            lot_max_m=round(float(np.clip(0.35 * size, 30.0, 90.0)), 3),
            street_gap_m=round(street, 3),
            passage_width_m=round(min(lerp(4.0, 3.0, d), street - 2.0), 3),
            corridor_width_m=round(lerp(3.5, 2.0, d), 3),
            cross_corridor_spacing_m=round(lerp(36.0, 24.0, d), 3),
            room_min_m=round(lerp(5.0, 3.5, d), 3),
            room_max_m=round(lerp(14.0, 9.0, d), 3),
            door_width_m=round(lerp(2.0, 1.5, d), 3),
            extra_door_probability=round(lerp(0.05, 0.35, d), 3),
            corridor_door_probability=round(lerp(0.8, 0.6, d), 3),
            hall_probability=round(lerp(0.3, 0.1, d), 3),
            stairwell_probability=round(lerp(0.1, 0.6, d), 3),
            clutter_density=round(lerp(0.0, 5.0, d), 3),
            entrances_max=int(round(lerp(1.0, 3.0, d))),
            outdoor_loop_probability=round(lerp(0.05, 0.4, d), 3),
            difficulty=d,
        )

    def params(self) -> dict[str, Any]:
        """All knobs (JSON-serialisable), without the difficulty label."""
        out = dataclasses.asdict(self)
        out.pop("difficulty")
        return out

    # --- generation --------------------------------------------------------------
    def generate(self, seed: int, name: str | None = None) -> World:
        """The urban world of ``seed``: same seed and knobs, byte-identical grid.

        Its provenance is ``{"generator": "urban", "params": ..., "seed": ...,
        "difficulty": ..., "attempt": ...}`` (``attempt``: which layout stream passed the
        area check).
        """
        seed = check_seed(seed)
        name = name if name is not None else f"urban-{seed}"
        return generate_in_range(lambda a: self._build(seed, a, name), REACHABLE_FRACTION_RANGE, self.size_m)

    def layout(self, seed: int, attempt: int = 0) -> "UrbanLayout":
        """The site plan (in metres) of layout attempt ``attempt`` of ``seed``."""
        return _plan(self, attempt_rng(check_seed(seed), attempt)).to_metres()

    def _build(self, seed: int, attempt: int, name: str) -> World:
        plan = _plan(self, attempt_rng(seed, attempt))
        free = _rasterise(plan, self.resolution, grid_side(self.size_m, self.resolution))
        provenance = {
            "generator": self.kind,
            "params": self.params(),
            "seed": seed,
            "difficulty": self.difficulty,
            "attempt": attempt,
        }
        return finalise(
            free,
            resolution=self.resolution,
            start_xy=(plan.start[0] * UNIT_M, plan.start[1] * UNIT_M),
            yaw=plan.start[2],
            name=name,
            kind=self.kind,
            difficulty=self.difficulty,
            provenance=provenance,
        )


@dataclasses.dataclass
class UrbanLayout:
    """A site plan. Rectangles are ``(x0, y0, x1, y1)``: half-open, in metres in
    :class:`UrbanLayout` and in 0.5 m units inside the generator.

    Attributes:
        buildings: outer footprint of each building.
        rooms: free floor pieces: ``(rect, kind)`` with kind ``room``, ``hall``,
            ``corridor`` or ``stairwell``.
        doors: ``(rect, axis)``: the piece of wall a doorway opens; ``axis`` 0 when the
            doorway's width runs along x (a wall along x), 1 along y.
        passages: outdoor passages and entrance paths (free).
        solids: furniture, pillars and stairwell dividers (occupied).
        start: (x, y, yaw) of the robot's start.
    """

    buildings: list[tuple]
    rooms: list[tuple]
    doors: list[tuple]
    passages: list[tuple]
    solids: list[tuple]
    start: tuple[float, float, float]

    def to_metres(self) -> "UrbanLayout":
        """This plan with unit rectangles converted to metres."""
        def m(r):
            return tuple(v * UNIT_M for v in r)

        return UrbanLayout(
            buildings=[m(r) for r in self.buildings],
            rooms=[(m(r), k) for r, k in self.rooms],
            doors=[(m(r), a) for r, a in self.doors],
            passages=[m(r) for r in self.passages],
            solids=[m(r) for r in self.solids],
            start=(self.start[0] * UNIT_M, self.start[1] * UNIT_M, self.start[2]),
        )


def _units(metres: float) -> int:
    return int(round(metres / UNIT_M))


class _Building:
    """Interior of one building, drawn in a local frame whose x is the long axis.

    Local (x, y) maps to the world as (ox + x, oy + y), or (ox + y, oy + x) when
    ``swap`` (a building taller than wide); ``openings`` reports world-frame sides.
    """

    def __init__(self, outer: Rect, gen: UrbanGenerator, rng: np.random.Generator) -> None:
        self.outer = outer
        x0, y0, x1, y1 = outer
        ix0, iy0, ix1, iy1 = x0 + _OUTER_WALL, y0 + _OUTER_WALL, x1 - _OUTER_WALL, y1 - _OUTER_WALL
        self.ox, self.oy = ix0, iy0
        self.swap = (iy1 - iy0) > (ix1 - ix0)
        self.lx, self.ly = (iy1 - iy0, ix1 - ix0) if self.swap else (ix1 - ix0, iy1 - iy0)
        self.gen, self.rng = gen, rng
        self.cw = max(_units(gen.corridor_width_m), 3)
        self.dw = _units(gen.door_width_m)
        # Rooms at least two doorways and a wall long, so neighbouring rooms always
        # share a doorway's span of wall.
        self.rmin = max(_units(gen.room_min_m), 2 * self.dw + _WALL)
        self.rmax = max(_units(gen.room_max_m), 2 * self.rmin + _WALL)
        self.rooms: list[tuple[Rect, str]] = []  # local
        self.doors: list[tuple[Rect, int]] = []  # local, axis along which the width runs
        self.solids: list[Rect] = []  # local
        self._layout()

    # -- local geometry -------------------------------------------------------
    def _layout(self) -> None:
        lx, ly, cw, rmin = self.lx, self.ly, self.cw, self.rmin
        rng = self.rng
        bands: list[tuple[int, int, str]] = []  # (y0, y1, side of the band facing the spine)
        if ly >= 2 * rmin + cw + 2 * _WALL:
            mid = (ly - cw) // 2
            slack = min(mid - rmin - _WALL, ly - cw - rmin - _WALL - mid)
            yc = mid + int(rng.integers(-slack // 3, slack // 3 + 1)) if slack > 0 else mid
            self.rooms.append(((0, yc, lx, yc + cw), "corridor"))
            bands = [(0, yc - _WALL, "N"), (yc + cw + _WALL, ly, "S")]
        elif ly >= rmin + cw + _WALL:
            if rng.random() < 0.5:
                self.rooms.append(((0, 0, lx, cw), "corridor"))
                bands = [(cw + _WALL, ly, "S")]
            else:
                self.rooms.append(((0, ly - cw, lx, ly), "corridor"))
                bands = [(0, ly - cw - _WALL, "N")]
        else:
            self.rooms.append(((0, 0, lx, ly), "hall"))
            return
        # Cross corridors, evenly spaced with jitter, leaving blocks of at least rmin.
        spacing = _units(self.gen.cross_corridor_spacing_m)
        k = max(int(round(lx / spacing)) - 1, 0)
        cuts: list[int] = []
        for i in range(k):
            xc = int(round((i + 1) * lx / (k + 1) - cw / 2 + rng.uniform(-0.15, 0.15) * spacing))
            lo = (cuts[-1] + cw + _WALL if cuts else 0) + rmin + _WALL
            if lo <= xc <= lx - rmin - _WALL - cw:
                cuts.append(xc)
                self.rooms.append(((xc, 0, xc + cw, ly), "corridor"))
        edges = [0] + [c + cw + _WALL for c in cuts]
        ends = [c - _WALL for c in cuts] + [lx]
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
            self.doors.append(((d, y1, d + self.dw, y1 + _WALL), 0))
        elif side == "S":
            self.doors.append(((d, y0 - _WALL, d + self.dw, y0), 0))
        elif side == "E":
            self.doors.append(((x1, d, x1 + _WALL, d + self.dw), 1))
        else:
            self.doors.append(((x0 - _WALL, d, x0, d + self.dw), 1))

    def _block(self, block: Rect, sides: list[str], at_west: bool, at_east: bool) -> None:
        rng, dw = self.rng, self.dw
        whole = block
        x0, y0, x1, y1 = block
        spine = sides[0]
        # Stairwell: a strip at the building's end, a divider wall from the spine side
        # leaving a U-shaped dead end; its one doorway opens from the spine.
        sw = max(10, 2 * dw + _WALL + 2)
        extra: list[Rect] = []  # a room behind the stairwell, if the block is deep
        stair_fits = x1 - x0 >= sw + _WALL + self.rmin
        if (at_west or at_east) and stair_fits and rng.random() < self.gen.stairwell_probability:
            if at_west:
                sx0, block = x0, (x0 + sw + _WALL, y0, x1, y1)
            else:
                sx0, block = x1 - sw, (x0, y0, x1 - sw - _WALL, y1)
            depth = y1 - y0
            sd = 14 if depth - 14 - _WALL >= self.rmin else depth  # 7 m deep
            if spine == "N":
                stair = (sx0, y1 - sd, sx0 + sw, y1)
                if sd < depth:
                    extra.append((sx0, y0, sx0 + sw, y1 - sd - _WALL))
            else:
                stair = (sx0, y0, sx0 + sw, y0 + sd)
                if sd < depth:
                    extra.append((sx0, y0 + sd + _WALL, sx0 + sw, y1))
            self.rooms.append((stair, "stairwell"))
            lane = (sw - _WALL) // 2
            self._door(spine, stair, sx0 + (lane - dw) // 2, sx0 + (lane - dw) // 2 + dw)
            if sd >= 10:
                length = sd - 4
                if spine == "N":
                    self.solids.append((sx0 + lane, y1 - length, sx0 + lane + _WALL, y1))
                else:
                    self.solids.append((sx0 + lane, y0, sx0 + lane + _WALL, y0 + length))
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
        rng, rmin, rmax = self.rng, self.rmin, self.rmax
        leaves: list[Rect] = []
        stack = [block]
        while stack:
            x0, y0, x1, y1 = stack.pop()
            w, h = x1 - x0, y1 - y0
            longest = max(w, h)
            if longest < 2 * rmin + _WALL or (longest <= rmax and rng.random() < 0.5):
                leaves.append((x0, y0, x1, y1))
                continue
            s = int(rng.integers(rmin, longest - rmin - _WALL + 1))
            if w >= h:
                stack += [(x0 + s + _WALL, y0, x1, y1), (x0, y0, x0 + s, y1)]
            else:
                stack += [(x0, y0 + s + _WALL, x1, y1), (x0, y0, x1, y0 + s)]
        return leaves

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
                if a[2] + _WALL == b[0]:  # b east of a: wall x in [a.x1, b.x0)
                    lo, hi = max(a[1], b[1]), min(a[3], b[3])
                    if hi - lo >= dw:
                        pairs.append((i, j, 1, a[2], lo, hi))
                if a[3] + _WALL == b[1]:  # b north of a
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
                self.doors.append(((c, d, c + _WALL, d + dw), 1))
            else:
                self.doors.append(((d, c, d + dw, c + _WALL), 0))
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
        x0, y0, x1, y1 = room[0] + _RING, room[1] + _RING, room[2] - _RING, room[3] - _RING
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
            ix0, iy0 = self.outer[0] + _OUTER_WALL, self.outer[1] + _OUTER_WALL
            ix1, iy1 = self.outer[2] - _OUTER_WALL, self.outer[3] - _OUTER_WALL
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


@dataclasses.dataclass
class _Plan:
    buildings: list[Rect]
    rooms: list[tuple[Rect, str]]
    doors: list[tuple[Rect, int]]
    passages: list[Rect]
    solids: list[Rect]
    start: tuple[float, float, float]  # units, units, radians

    def to_metres(self) -> UrbanLayout:
        return UrbanLayout(self.buildings, self.rooms, self.doors, self.passages, self.solids, self.start).to_metres()


def _split_site(gen: UrbanGenerator, rng: np.random.Generator, root: Rect, gap: int):
    """Lots and street centre lines of the site: ("v", x, y0, y1) / ("h", y, x0, x1)."""
    lmin, lmax = _units(gen.lot_min_m), _units(gen.lot_max_m)
    lots: list[Rect] = []
    streets: list[tuple[str, int, int, int]] = []
    stack = [root]
    half = gap // 2
    while stack:
        x0, y0, x1, y1 = stack.pop()
        w, h = x1 - x0, y1 - y0
        longest = max(w, h)
        if longest < 2 * lmin + gap or (longest <= lmax and rng.random() < 0.5):
            lots.append((x0, y0, x1, y1))
            continue
        s = int(rng.integers(lmin, longest - lmin - gap + 1))
        if w >= h:
            xs = x0 + s
            lo = y0 - half if y0 != root[1] else y0
            hi = y1 + half if y1 != root[3] else y1
            streets.append(("v", xs + half, lo, hi))
            stack += [(xs + gap, y0, x1, y1), (x0, y0, xs, y1)]
        else:
            ys = y0 + s
            lo = x0 - half if x0 != root[0] else x0
            hi = x1 + half if x1 != root[2] else x1
            streets.append(("h", ys + half, lo, hi))
            stack += [(x0, ys + gap, x1, y1), (x0, y0, x1, ys)]
    return lots, streets


def _plan(gen: UrbanGenerator, rng: np.random.Generator) -> _Plan:
    side = int(gen.size_m / UNIT_M)
    root = (_SITE_BORDER, _SITE_BORDER, side - _SITE_BORDER, side - _SITE_BORDER)
    gap = 2 * max(int(round(gen.street_gap_m / (2 * UNIT_M))), 2)
    half = gap // 2
    pw = _units(gen.passage_width_m)
    lots, streets = _split_site(gen, rng, root, gap)

    # Buildings, lot by lot in random order, until the footprint target is met.
    target = gen.building_coverage * side * side
    built: list[tuple[Rect, Rect]] = []  # (lot, building)
    covered = 0
    for i in rng.permutation(len(lots)):
        if covered >= target and len(built) >= 2:
            break
        lx0, ly0, lx1, ly1 = lots[int(i)]
        sb = rng.integers(2, 7, 4)  # setbacks 1–3 m: W, S, E, N
        b = (lx0 + int(sb[0]), ly0 + int(sb[1]), lx1 - int(sb[2]), ly1 - int(sb[3]))
        area = (b[2] - b[0]) * (b[3] - b[1])
        if len(built) >= 2 and covered + area > 1.15 * target:
            continue  # a smaller lot may still fit under the target
        built.append((lots[int(i)], b))
        covered += area

    plan = _Plan([], [], [], [], [], (0.0, 0.0, 0.0))
    entrances: list[tuple[tuple[int, int], Rect, float]] = []  # (street point, passage, yaw into building)
    for lot, outer in built:
        bld = _Building(outer, gen, rng)
        plan.buildings.append(outer)
        plan.rooms += [(bld.to_world(r), k) for r, k in bld.rooms]
        plan.doors += [(bld.to_world(r), a ^ int(bld.swap)) for r, a in bld.doors]
        plan.solids += [bld.to_world(r) for r in bld.solids]
        street_side = {"W": lot[0] != root[0], "S": lot[1] != root[1], "E": lot[2] != root[2], "N": lot[3] != root[3]}
        options = [o for o in bld.openings() if street_side[o[0]]]
        if not options:
            continue
        # Corridor ends first, then rooms; one entrance per side at most.
        order = sorted(range(len(options)), key=lambda j: (not options[j][3], float(rng.random())))
        want = 1 + sum(rng.random() < 0.5 for _ in range(gen.entrances_max - 1))
        used_sides: list[str] = []
        for j in order:
            fside, lo, hi, _ = options[j]
            if fside in used_sides or len(used_sides) >= want:
                continue
            used_sides.append(fside)
            ew = min(pw, hi - lo)
            d = int(rng.integers(lo, hi - ew + 1))
            mid = d + ew / 2
            x0, y0, x1, y1 = outer
            if fside == "W":
                cl = lot[0] - half
                plan.doors.append(((x0, d, x0 + _OUTER_WALL, d + ew), 1))
                path, yaw, pt = (cl - pw // 2, d, x0, d + ew), 0.0, (cl, int(mid))
            elif fside == "E":
                cl = lot[2] + half
                plan.doors.append(((x1 - _OUTER_WALL, d, x1, d + ew), 1))
                path, yaw, pt = (x1, d, cl - pw // 2 + pw, d + ew), math.pi, (cl, int(mid))
            elif fside == "S":
                cl = lot[1] - half
                plan.doors.append(((d, y0, d + ew, y0 + _OUTER_WALL), 0))
                path, yaw, pt = (d, cl - pw // 2, d + ew, y0), math.pi / 2, (int(mid), cl)
            else:
                cl = lot[3] + half
                plan.doors.append(((d, y1 - _OUTER_WALL, d + ew, y1), 0))
                path, yaw, pt = (d, y1, d + ew, cl - pw // 2 + pw), -math.pi / 2, (int(mid), cl)
            plan.passages.append(path)
            entrances.append((pt, path, yaw))

    plan.passages += _streets(streets, [e[0] for e in entrances], pw, gen.outdoor_loop_probability, rng)

    if entrances:
        # Start on the entrance path nearest the world origin, facing the building.
        k = int(np.argmin([(p[0] + p[2]) ** 2 + (p[1] + p[3]) ** 2 for _, p, _ in entrances]))
        _, p, yaw = entrances[k]
        plan.start = ((p[0] + p[2]) / 2, (p[1] + p[3]) / 2, yaw)
    else:
        r, _ = next(((r, k) for r, k in plan.rooms if k == "corridor"), plan.rooms[0])
        plan.start = ((r[0] + r[2]) / 2, (r[1] + r[3]) / 2, 0.0)
    return plan


def _streets(
    streets: list[tuple[str, int, int, int]],
    points: list[tuple[int, int]],
    pw: int,
    loop_p: float,
    rng: np.random.Generator,
) -> list[Rect]:
    """Passage rectangles along the street pieces that join ``points`` (shortest paths
    from the first), plus extra pieces kept with ``loop_p`` when they touch the network."""
    if len(points) < 2 or not streets:
        return []
    # Positions along each street: its ends, the ends of streets that meet it, entrances.
    stops: list[list[int]] = []
    for orient, c, lo, hi in streets:
        here = [lo, hi]
        for o2, c2, lo2, hi2 in streets:
            if o2 != orient and (lo2 == c or hi2 == c) and lo <= c2 <= hi:
                here.append(c2)
        for px, py in points:
            along, across = (py, px) if orient == "v" else (px, py)
            if across == c and lo <= along <= hi:
                here.append(along)
        stops.append(sorted(set(here)))
    node_id: dict[tuple[int, int], int] = {}

    def node(p: tuple[int, int]) -> int:
        if p not in node_id:
            node_id[p] = len(node_id)
        return node_id[p]

    pieces = []  # (a, b, rect)
    half = pw // 2
    for (orient, c, _, _), here in zip(streets, stops):
        for a, b in zip(here[:-1], here[1:]):
            if orient == "v":
                pa, pb, rect = (c, a), (c, b), (c - half, a - half, c - half + pw, b - half + pw)
            else:
                pa, pb, rect = (a, c), (b, c), (a - half, c - half, b - half + pw, c - half + pw)
            pieces.append((node(pa), node(pb), rect, b - a))
    n = len(node_id)
    rows = [p[0] for p in pieces] + [p[1] for p in pieces]
    cols = [p[1] for p in pieces] + [p[0] for p in pieces]
    weights = [max(p[3], 1) for p in pieces] * 2
    graph = csr_matrix((weights, (rows, cols)), shape=(n, n))
    targets = [node_id[p] for p in points if p in node_id]
    _, pred = dijkstra(graph, directed=False, indices=targets[0], return_predecessors=True)
    index = {}
    for i, (a, b, _, _) in enumerate(pieces):
        index[(min(a, b), max(a, b))] = i
    keep = np.zeros(len(pieces), dtype=bool)
    on = np.zeros(n, dtype=bool)
    on[targets[0]] = True
    for t in targets[1:]:
        while t != targets[0] and pred[t] >= 0:
            keep[index[(min(t, pred[t]), max(t, pred[t]))]] = True
            on[t] = True
            t = int(pred[t])
    for i, (a, b, _, _) in enumerate(pieces):
        if not keep[i] and (on[a] or on[b]) and rng.random() < loop_p:
            keep[i] = True
            on[a] = on[b] = True
    return [pieces[i][2] for i in np.flatnonzero(keep)]


def _rasterise(plan: _Plan, resolution: float, side: int) -> np.ndarray:
    """Bool (side, side) free mask of ``plan``.

    Free floor is rounded inwards to whole cells, so a 0.5 m wall never vanishes on a
    coarse grid; a doorway is cut outwards through its wall and is at least
    ``passage_cells`` wide; solids are rounded outwards.
    """
    f = UNIT_M / resolution  # cells per unit
    need = passage_cells(resolution)
    free = np.zeros((side, side), dtype=bool)

    def inward(r):
        return (max(math.ceil(r[0] * f - 1e-9), 0), max(math.ceil(r[1] * f - 1e-9), 0),
                min(math.floor(r[2] * f + 1e-9), side), min(math.floor(r[3] * f + 1e-9), side))

    def outward(r):
        return (max(math.floor(r[0] * f + 1e-9), 0), max(math.floor(r[1] * f + 1e-9), 0),
                min(math.ceil(r[2] * f - 1e-9), side), min(math.ceil(r[3] * f - 1e-9), side))

    for r, _ in plan.rooms:
        c0, r0, c1, r1 = inward(r)
        free[r0:r1, c0:c1] = True
    for r in plan.passages:
        c0, r0, c1, r1 = inward(r)
        free[r0:r1, c0:c1] = True
    for r, axis in plan.doors:
        i = inward(r)
        o = outward(r)
        if axis == 0:  # width along x
            c0, c1 = i[0], i[2]
            if c1 - c0 < need:
                c0 = int(math.floor((i[0] + i[2] - need) / 2))
                c1 = c0 + need
            free[o[1]:o[3], max(c0, 0):c1] = True
        else:
            r0, r1 = i[1], i[3]
            if r1 - r0 < need:
                r0 = int(math.floor((i[1] + i[3] - need) / 2))
                r1 = r0 + need
            free[max(r0, 0):r1, o[0]:o[2]] = True
    for r in plan.solids:
        c0, r0, c1, r1 = outward(r)
        free[r0:r1, c0:c1] = False
    return free


__all__ = ["REACHABLE_FRACTION_RANGE", "UNIT_M", "UrbanGenerator", "UrbanLayout"]
