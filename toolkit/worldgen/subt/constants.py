"""Constants of the SubT importer: include type names and geometry rules (metres).

The rules they set are described in the package docstring (``toolkit.worldgen.subt``).
"""

from __future__ import annotations

from toolkit.worldgen import artifacts

# --- include types ------------------------------------------------------------------
#: Suffix of tile variants that share the geometry of the plain tile.
LIGHTS_SUFFIX = " Lights"
#: Closes the opening it sits at.
BLOCKER_TYPE = "Tunnel Tile Blocker"
#: Include name of the staging area (the start).
STAGING_NAME = "staging_area"
#: Small obstacle around the tunnel staging area (the model name ends in a space, which is
#: stripped here like every type name).
JERSEY_BARRIER_TYPE = "Jersey Barrier"
#: Objects that SubT teams searched for: not structure; they become the world's artifacts.
ARTIFACT_TYPES = frozenset(artifacts.ARTIFACT_TYPES)
#: Includes that are not drawn as walls.
NON_STRUCTURAL_TYPES = frozenset({BLOCKER_TYPE, "Base Station", "Fiducial", JERSEY_BARRIER_TYPE}) | ARTIFACT_TYPES

# --- geometry (metres) ----------------------------------------------------------------
#: Wall thickness between two tiles whose extents touch (each tile keeps half of it).
WALL_M = 1.0
#: Largest half-width of a corridor band (and of a room's axial opening), per family,
#: before half a wall is taken off: urban corridors 7 m wide, tunnels 5 m.
BAND_HALF_WIDTH_CAP_M = {"urban": 4.0, "tunnel": 3.0}
#: Half-width of an off-axis opening (a door into a service room or the staging area).
DOOR_HALF_WIDTH_M = 1.0
#: An opening is axial when its tile-frame x or y is within this of 0.
AXIAL_TOL_M = 0.5
#: A blocker closes the openings at the opening point nearest to it (horizontally, all
#: tiles), if that point is within this distance (the shipped worlds put blockers 0-1 m
#: (tunnel) and 0-4 m (urban) from the opening they close) ...
BLOCKER_XY_TOL_M = 4.5
#: ... and only those with blocker z - opening z in this range (blockers stand on the
#: floor of the level they close: 0-3 m above the opening's z), so that a blocker on one
#: storey leaves an opening of another storey at the same point open.
BLOCKER_DZ_M = (-1.0, 3.5)
# Openings within this of a blocker's nearest opening point are at that point.
SAME_POINT_M = 0.5
#: Two tiles whose extents overlap by a strip at most this deep get a wall along it.
SEAM_SLOP_M = 1.5
#: Two openings of different tiles closer than this (horizontally) face each other.
MATCH_TOL_M = 1.0
#: Jersey barrier box (length along its x, width), metres.
JERSEY_BARRIER_SIZE_M = (4.0, 0.6)
#: Occupied margin around the union of the tiles.
MARGIN_M = 3.0
#: Robot spawn point in the staging area's frame, per staging type (osrf/subt launch files:
#: urban_circuit.ign spawnWorldXPos/YPos = 6, 27; the tunnel circuit spawns at 0, 0).
STAGING_SPAWN_M = {"Urban Starting Area": (6.0, 27.0), "subt_tunnel_staging_area": (0.0, 0.0)}
#: Difficulty = reachable free area / this, clipped to [0, 1] (bigger courses take longer
#: to search; the largest shipped courses reach about 0.9).
DIFFICULTY_AREA_M2 = 40_000.0

#: Largest coordinate (and angle) a world file or the catalog may give, metres (radians):
#: the SubT courses span a few hundred metres; 100 km is far beyond any, and keeps every
#: sum and cell index of the geometry finite.
MAX_COORDINATE_M = 1e5

# Cell centres on a shape's edge count as outside (so edges that fall on cell centres,
# as at 1 m resolution, give walls at least as thick as asked).
EPS = 1e-6
