"""Artifacts: the objects a SubT team searched for (survivors, backpacks, phones, ...).

The DARPA SubT Challenge scored teams by artifacts found, not by square metres. A world
carries its artifacts as ``Artifact(type, x, y)``: the model name of the SubT world
files (``ARTIFACT_TYPES``) and a position in metres in the world frame, on a free cell
that a camera on the robot could see (``World`` checks the cell is free). Storeys are
projected like the structure: only x and y are kept.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

from toolkit.errors import AutosearchError

SURVIVOR = "Rescue Randy Sitting"
BACKPACK = "JanSport Backpack Red"
PHONE = "Samsung J8 Black"
DRILL = "Black and Decker Cordless Drill"
EXTINGUISHER = "Fire Extinguisher"
VENT = "Vent"
GAS = "Gas"

#: Every artifact type, in a fixed order: a type's index is its code in the simulator.
ARTIFACT_TYPES = (SURVIVOR, BACKPACK, PHONE, DRILL, EXTINGUISHER, VENT, GAS)
#: Short names for tables and legends.
SHORT_NAMES = {SURVIVOR: "survivor", BACKPACK: "backpack", PHONE: "phone", DRILL: "drill",
               EXTINGUISHER: "extinguisher", VENT: "vent", GAS: "gas"}
#: The types of each SubT circuit (the Tunnel and Urban Circuit rules), used by the
#: procedural generators of the same kind of world.
TUNNEL_TYPES = (SURVIVOR, BACKPACK, PHONE, DRILL, EXTINGUISHER)
URBAN_TYPES = (SURVIVOR, BACKPACK, PHONE, VENT, GAS)


@dataclasses.dataclass(frozen=True)
class Artifact:
    """One artifact: its type (one of ``ARTIFACT_TYPES``) and position (x, y) in metres."""

    type: str
    x: float
    y: float

    def as_dict(self) -> dict[str, Any]:
        return {"type": self.type, "x": self.x, "y": self.y}


def to_artifacts(items: Iterable[Any], world: str = "world") -> tuple[Artifact, ...]:
    """Artifacts from ``Artifact``s or mappings with ``type``, ``x`` and ``y`` (bank
    entries), checked: a known type and a finite position."""
    out = []
    for k, a in enumerate(items):
        if isinstance(a, Mapping):
            try:
                a = Artifact(a["type"], a["x"], a["y"])
            except KeyError as exc:
                raise AutosearchError(f"world {world!r}: artifact {k} has no {exc.args[0]!r}: give type, x and y") from None
        if not isinstance(a, Artifact):
            raise AutosearchError(f"world {world!r}: artifact {k} is a {type(a).__name__}, not an Artifact")
        if a.type not in ARTIFACT_TYPES:
            raise AutosearchError(f"world {world!r}: artifact {k} has unknown type {a.type!r}; "
                                  f"use one of {', '.join(ARTIFACT_TYPES)}")
        try:
            x, y = float(a.x), float(a.y)
        except (TypeError, ValueError):
            x = y = math.nan
        if not (math.isfinite(x) and math.isfinite(y)):
            raise AutosearchError(f"world {world!r}: artifact {k} ({a.type}) has position ({a.x!r}, {a.y!r}); "
                                  "give finite x and y in metres")
        out.append(Artifact(a.type, x, y))
    return tuple(out)


def type_counts(artifacts: Iterable[Any]) -> dict[str, int]:
    """Artifacts per short type name (types in ``ARTIFACT_TYPES`` order), of
    ``Artifact``s or bank entries."""
    counts: dict[str, int] = {}
    for a in artifacts:
        t = a["type"] if isinstance(a, Mapping) else a.type
        counts[t] = counts.get(t, 0) + 1
    return {SHORT_NAMES[t]: counts[t] for t in ARTIFACT_TYPES if t in counts}
