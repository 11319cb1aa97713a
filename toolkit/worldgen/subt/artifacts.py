"""The artifacts of a SubT world file, placed on the imported map.

Each artifact include keeps its type and its (x, y); its z is dropped, as every storey
is projected onto one map. The interiors are schematic (rooms are open boxes, corridors
bands), so a few artifacts stand where the import drew wall or cut off an unreachable
pocket: those move to the nearest free cell that the robot's camera could see (within
``ARTIFACT_SNAP_M``; farther ones are dropped), and the provenance says which and how far.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import ndimage

from toolkit.worldgen.artifacts import Artifact
from toolkit.worldgen.subt.sdf import Include
from toolkit.worldgen.world import World

#: Farthest an artifact moves onto the drawn free space, metres. The shipped courses
#: need at most 5.5 m (urban_circuit_05: a vent in a service-room nook the schematic
#: tile leaves out); every artifact of every shipped course is kept.
ARTIFACT_SNAP_M = 6.0


def place_artifacts(includes: Sequence[Include], world: World) -> tuple[tuple[Artifact, ...], dict[str, Any]]:
    """(artifacts on ``world``'s seeable free cells, a provenance record of moves and drops)."""
    seeable = world.reachable_free
    # nearest seeable cell of every cell, by the Euclidean distance transform of the rest
    dist, (near_r, near_c) = ndimage.distance_transform_edt(~seeable, return_indices=True)
    rows, cols = world.shape
    kept, moved, dropped = [], [], []
    for inc in includes:
        r, c = world.cell_of(inc.x, inc.y)
        if 0 <= r < rows and 0 <= c < cols and seeable[r, c]:
            kept.append(Artifact(inc.type, inc.x, inc.y))
            continue
        if 0 <= r < rows and 0 <= c < cols:
            d, nr, nc = float(dist[r, c]) * world.resolution, int(near_r[r, c]), int(near_c[r, c])
        else:  # outside the grid: the nearest seeable cell by brute force
            rr, cc = np.nonzero(seeable)
            k = int(np.argmin((rr - r) ** 2 + (cc - c) ** 2))
            nr, nc = int(rr[k]), int(cc[k])
            d = math.hypot(nr - r, nc - c) * world.resolution
        note = {"name": inc.name, "type": inc.type, "x": inc.x, "y": inc.y, "z": inc.z, "distance_m": round(d, 3)}
        if d > ARTIFACT_SNAP_M:
            dropped.append(note)
            continue
        x, y = world.centre_of(nr, nc)
        kept.append(Artifact(inc.type, x, y))
        moved.append(note)
    record = {"kept": len(kept), "moved": moved, "dropped": dropped,
              "rule": f"z dropped (storeys projected); an artifact off the drawn free space moves to the nearest "
                      f"cell the camera could see, if within {ARTIFACT_SNAP_M:g} m, else is dropped"}
    return tuple(kept), record
