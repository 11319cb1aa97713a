"""Site planning of the urban generator (:mod:`toolkit.worldgen.urban`, steps 1 and 3 of
its layout): the site split into lots and streets, buildings placed on lots up to the
coverage target (interiors from :mod:`toolkit.worldgen.urban_buildings`), entrances on
facades that face a street, the outdoor passages that join them, and the robot's start.
"""

from __future__ import annotations

import dataclasses
import math
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from toolkit.worldgen.urban_buildings import Building
from toolkit.worldgen.urban_knobs import UrbanKnobs
from toolkit.worldgen.urban_lattice import OUTER_WALL, SITE_BORDER, UNIT_M, Rect, bsp_split, units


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


@dataclasses.dataclass
class Plan:
    buildings: list[Rect]
    rooms: list[tuple[Rect, str]]
    doors: list[tuple[Rect, int]]
    passages: list[Rect]
    solids: list[Rect]
    start: tuple[float, float, float]  # units, units, radians

    def to_metres(self) -> UrbanLayout:
        return UrbanLayout(self.buildings, self.rooms, self.doors, self.passages, self.solids, self.start).to_metres()


def split_site(gen: UrbanKnobs, rng: np.random.Generator, root: Rect, gap: int):
    """Lots and street centre lines of the site: ("v", x, y0, y1) / ("h", y, x0, x1)."""
    streets: list[tuple[str, int, int, int]] = []
    half = gap // 2

    def street(axis: str, at: int, piece: Rect) -> None:
        x0, y0, x1, y1 = piece
        if axis == "v":  # a street runs on into the crossing ones, except at the site's edge
            streets.append(("v", at + half, y0 - half if y0 != root[1] else y0, y1 + half if y1 != root[3] else y1))
        else:
            streets.append(("h", at + half, x0 - half if x0 != root[0] else x0, x1 + half if x1 != root[2] else x1))

    lots = bsp_split(rng, root, units(gen.lot_min_m), units(gen.lot_max_m), gap, street)
    return lots, streets


def plan_site(gen: UrbanKnobs, rng: np.random.Generator) -> Plan:
    side = int(gen.size_m / UNIT_M)
    root = (SITE_BORDER, SITE_BORDER, side - SITE_BORDER, side - SITE_BORDER)
    gap = 2 * max(int(round(gen.street_gap_m / (2 * UNIT_M))), 2)
    half = gap // 2
    pw = units(gen.passage_width_m)
    lots, streets = split_site(gen, rng, root, gap)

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

    plan = Plan([], [], [], [], [], (0.0, 0.0, 0.0))
    entrances: list[tuple[tuple[int, int], Rect, float]] = []  # (street point, passage, yaw into building)
    for lot, outer in built:
        bld = Building(outer, gen, rng)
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
                plan.doors.append(((x0, d, x0 + OUTER_WALL, d + ew), 1))
                path, yaw, pt = (cl - pw // 2, d, x0, d + ew), 0.0, (cl, int(mid))
            elif fside == "E":
                cl = lot[2] + half
                plan.doors.append(((x1 - OUTER_WALL, d, x1, d + ew), 1))
                path, yaw, pt = (x1, d, cl - pw // 2 + pw, d + ew), math.pi, (cl, int(mid))
            elif fside == "S":
                cl = lot[1] - half
                plan.doors.append(((d, y0, d + ew, y0 + OUTER_WALL), 0))
                path, yaw, pt = (d, cl - pw // 2, d + ew, y0), math.pi / 2, (int(mid), cl)
            else:
                cl = lot[3] + half
                plan.doors.append(((d, y1 - OUTER_WALL, d + ew, y1), 0))
                path, yaw, pt = (d, y1, d + ew, cl - pw // 2 + pw), -math.pi / 2, (int(mid), cl)
            plan.passages.append(path)
            entrances.append((pt, path, yaw))

    plan.passages += street_passages(streets, [e[0] for e in entrances], pw, gen.outdoor_loop_probability, rng)

    if entrances:
        # Start on the entrance path nearest the world origin, facing the building.
        k = int(np.argmin([(p[0] + p[2]) ** 2 + (p[1] + p[3]) ** 2 for _, p, _ in entrances]))
        _, p, yaw = entrances[k]
        plan.start = ((p[0] + p[2]) / 2, (p[1] + p[3]) / 2, yaw)
    else:
        r, _ = next(((r, k) for r, k in plan.rooms if k == "corridor"), plan.rooms[0])
        plan.start = ((r[0] + r[2]) / 2, (r[1] + r[3]) / 2, 0.0)
    return plan


def street_passages(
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


__all__ = ["Plan", "UrbanLayout", "plan_site", "split_site", "street_passages"]
