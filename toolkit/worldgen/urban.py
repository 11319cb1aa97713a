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

Every world of ``from_difficulty`` (40–300 m) lies in ``REACHABLE_FRACTION_RANGE``
(18–42 %) of the square as reachable area (the World's ``reachable_area_m2``):
buildings are added until their footprint reaches ``building_coverage`` (30–34 %)
without passing it by more than 15 %, and a layout outside the range is redrawn from the
next attempt's stream (at most ``MAX_ATTEMPTS``). The measured shares per size and the
generation time are in docs/results/2026-12-13-world-generator-statistics.md.

Code: ``urban_knobs`` holds the knobs; this module checks them and turns a plan into the
World's grid; steps 1 and 3
(lots, streets, entrances, passages) are in :mod:`toolkit.worldgen.urban_site`, steps 2
and 4 (building interiors and furniture) in :mod:`toolkit.worldgen.urban_buildings`, and
the 0.5 m layout lattice they share in :mod:`toolkit.worldgen.urban_lattice`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from toolkit.worldgen.procedural import ProceduralGenerator, check_between, grid_side, lerp, passage_cells, ramp
from toolkit.worldgen.urban_knobs import UrbanKnobs
from toolkit.worldgen.urban_lattice import UNIT_M
from toolkit.worldgen.urban_site import Plan, UrbanLayout, plan_site

#: Accepted reachable area / size_m² of an urban world (worlds of ``from_difficulty``).
REACHABLE_FRACTION_RANGE = (0.18, 0.42)


@dataclasses.dataclass(frozen=True)
class UrbanGenerator(UrbanKnobs, ProceduralGenerator):
    """Urban worlds from the knobs of ``UrbanKnobs``; ``generate(seed)`` draws one
    (deterministic per seed)."""

    kind: ClassVar[str] = "urban"
    REACHABLE_FRACTION_RANGE: ClassVar[tuple[float, float]] = REACHABLE_FRACTION_RANGE

    def _check_knobs(self, size: float) -> None:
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
        self._check_units(
            "extra_door_probability", "corridor_door_probability", "hall_probability",
            "stairwell_probability", "outdoor_loop_probability",
        )
        check_between("clutter_density", self.clutter_density, 0.0, 20.0, unit="per 100 m²")
        check_between("entrances_max", self.entrances_max, 1, 4, unit="")

    # --- knobs of a difficulty (``from_difficulty``: ProceduralGenerator) ---------
    @staticmethod
    def _knobs_for(d: float, size: float) -> dict[str, Any]:
        """Knobs for difficulty ``d`` in [0, 1] on a square of ``size`` metres.

        Harder means narrower corridors (3.5 → 2 m) and doorways (2 → 1.5 m), smaller and
        so more rooms (sides 5–14 m → 3.5–9 m: more branching), more extra doorways
        (0.05 → 0.35) and entrances (1 → 3) and outdoor loops (0.05 → 0.4), more stairwell
        dead ends (0.1 → 0.6), fewer open halls (0.3 → 0.1) and more furniture
        (0 → 5 pieces per 100 m²). Lots and streets scale with the size (lots 14–36 m to
        30–90 m, streets 6–10 m).
        """
        street = float(np.clip(0.04 * size, 6.0, 10.0))
        return dict(
            building_coverage=ramp(0.3, 0.34, d),
            lot_min_m=round(float(np.clip(0.2 * size, 14.0, 36.0)), 3),
            lot_max_m=round(float(np.clip(0.35 * size, 30.0, 90.0)), 3),
            street_gap_m=round(street, 3),
            passage_width_m=round(min(lerp(4.0, 3.0, d), street - 2.0), 3),
            corridor_width_m=ramp(3.5, 2.0, d),
            cross_corridor_spacing_m=ramp(36.0, 24.0, d),
            room_min_m=ramp(5.0, 3.5, d),
            room_max_m=ramp(14.0, 9.0, d),
            door_width_m=ramp(2.0, 1.5, d),
            extra_door_probability=ramp(0.05, 0.35, d),
            corridor_door_probability=ramp(0.8, 0.6, d),
            hall_probability=ramp(0.3, 0.1, d),
            stairwell_probability=ramp(0.1, 0.6, d),
            clutter_density=ramp(0.0, 5.0, d),
            entrances_max=int(round(lerp(1.0, 3.0, d))),
            outdoor_loop_probability=ramp(0.05, 0.4, d),
        )

    # --- generation (``generate`` and ``params``: ProceduralGenerator) -------------
    def layout(self, seed: int, attempt: int = 0) -> "UrbanLayout":
        """The site plan (in metres) of layout attempt ``attempt`` of ``seed``."""
        return plan_site(self, self._layout_rng(seed, attempt)).to_metres()

    def _draw(self, rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float], float]:
        plan = plan_site(self, rng)
        free = _rasterise(plan, self.resolution, grid_side(self.size_m, self.resolution))
        return free, (plan.start[0] * UNIT_M, plan.start[1] * UNIT_M), plan.start[2]


def _rasterise(plan: Plan, resolution: float, side: int) -> np.ndarray:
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
