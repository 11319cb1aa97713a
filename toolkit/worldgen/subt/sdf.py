"""Parsing a SubT world file (``.sdf``): its ``<include>`` elements."""

from __future__ import annotations

import dataclasses
import math
import urllib.parse
import xml.etree.ElementTree as ET

from toolkit.errors import AutosearchError
from toolkit.worldgen.subt.constants import MAX_COORDINATE_M


@dataclasses.dataclass(frozen=True)
class Include:
    """One ``<include>`` of a world file: name, type (URL-decoded, stripped) and pose."""

    name: str
    type: str
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float


def parse_sdf(data: bytes, source: str = "<sdf>") -> list[Include]:
    """The ``<include>`` elements of a world file, in file order."""
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise AutosearchError(f"SubT world {source!r} is not valid XML ({exc}): pass an unmodified SubT world .sdf") from None
    includes = []
    for i, inc in enumerate(root.iter("include")):
        name = (inc.findtext("name") or "").strip()
        uri = inc.findtext("uri")
        label = f"include {i + 1}" + (f" ({name!r})" if name else "")
        if uri is None or not uri.strip():
            raise AutosearchError(f"SubT world {source!r}: {label} has no <uri>; every include needs one ending in its model name")
        type_name = urllib.parse.unquote(uri.strip().rstrip("/").rsplit("/", 1)[-1]).strip()
        pose_text = inc.findtext("pose")
        try:
            pose = [float(v) for v in pose_text.split()] if pose_text is not None else [0.0] * 6
        except ValueError:
            pose = []
        if len(pose) != 6 or not all(math.isfinite(v) for v in pose):
            raise AutosearchError(f"SubT world {source!r}: {label} has pose {pose_text!r}; give six numbers 'x y z roll pitch yaw'")
        if max(map(abs, pose)) > MAX_COORDINATE_M:
            raise AutosearchError(f"SubT world {source!r}: {label} has pose {pose_text!r}, beyond {MAX_COORDINATE_M:g} m "
                                  "(or rad) of the world origin: give the pose in metres and radians")
        includes.append(Include(name, type_name, *pose))
    if not includes:
        raise AutosearchError(f"SubT world {source!r} has no <include> elements: pass a SubT world .sdf (a list of tile includes)")
    return includes
