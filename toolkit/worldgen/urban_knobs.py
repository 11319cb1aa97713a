"""The knobs of the urban generator (:mod:`toolkit.worldgen.urban`), in a module of
their own below the site and building planners that read them (no import circle)."""

from __future__ import annotations

import dataclasses

from toolkit.worldgen.constants import DEFAULT_RESOLUTION


@dataclasses.dataclass(frozen=True)
class UrbanKnobs:
    """Every setting of an urban world (metres unless said); checked by ``UrbanGenerator``."""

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
