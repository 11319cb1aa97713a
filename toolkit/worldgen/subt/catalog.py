"""The tile catalog (``tile_catalog.json``): tile types and loading them."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.worldgen.subt.constants import LIGHTS_SUFFIX, MAX_COORDINATE_M
from toolkit.worldgen.subt.files import read_bytes


@dataclasses.dataclass(frozen=True)
class TileType:
    """One catalog entry, tile frame, metres.

    Attributes:
        name: catalog name (without `` Lights``).
        kind: ``room`` or ``corridor``.
        footprint: (xmin, xmax, ymin, ymax) axis-aligned box.
        connections: float64 (K, 3) opening positions (x, y, z).
        guessed: the footprint was guessed, not measured.
    """

    name: str
    kind: str
    footprint: tuple[float, float, float, float]
    connections: np.ndarray
    guessed: bool


def base_type(name: str) -> str:
    """The catalog name of a tile type: ``name`` without a trailing `` Lights``."""
    return name[: -len(LIGHTS_SUFFIX)] if name.endswith(LIGHTS_SUFFIX) else name


def load_catalog(path: str | os.PathLike) -> dict[str, TileType]:
    """Read ``tile_catalog.json``: {type name: TileType}. Raises ``AutosearchError`` on a
    missing, unreadable or malformed file, naming the entry and field at fault."""
    path = Path(path)
    return parse_catalog(read_bytes(path, "SubT tile catalog", CATALOG_FIX), path)


CATALOG_FIX = "pass the tile_catalog.json of the SubT worlds with --catalog"


def parse_catalog(raw: bytes, path: Path) -> dict[str, TileType]:
    try:
        data = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AutosearchError(f"SubT tile catalog {str(path)!r} is not valid JSON ({exc}): pass an unmodified tile_catalog.json") from None
    tiles = data.get("tiles") if isinstance(data, dict) else None
    if not isinstance(tiles, dict):
        raise AutosearchError(f"SubT tile catalog {str(path)!r} has no 'tiles' object: pass an unmodified tile_catalog.json")
    out: dict[str, TileType] = {}
    for name, entry in tiles.items():
        where = f"SubT tile catalog {str(path)!r}, tile {name!r}"
        try:
            kind = entry["kind"]
            fp = entry["footprint_m"]
            box = tuple(float(fp[k]) for k in ("xmin", "xmax", "ymin", "ymax"))
            conns = np.asarray(entry["connections_xyz_m"], dtype=np.float64).reshape(-1, 3)
        except (KeyError, TypeError, ValueError):
            raise AutosearchError(
                f"{where}: needs 'kind', 'footprint_m' {{xmin, xmax, ymin, ymax}} and 'connections_xyz_m' [[x, y, z], ...]; fix the entry"
            ) from None
        if kind not in ("room", "corridor"):
            raise AutosearchError(f"{where}: kind must be 'room' or 'corridor', got {kind!r}")
        if not (all(math.isfinite(v) for v in box) and box[0] < box[1] and box[2] < box[3]) or not np.isfinite(conns).all():
            raise AutosearchError(f"{where}: footprint_m needs xmin < xmax and ymin < ymax, all finite, and finite connections")
        if max(map(abs, box)) > MAX_COORDINATE_M or (conns.size and np.abs(conns).max() > MAX_COORDINATE_M):
            raise AutosearchError(f"{where}: footprint_m and connections_xyz_m must lie within {MAX_COORDINATE_M:g} m of "
                                  "the tile origin (metres in the tile frame); fix the entry")
        guessed = entry.get("footprint_source") == "guessed"
        out[name.strip()] = TileType(name.strip(), kind, box, conns, guessed)  # type: ignore[arg-type]
    return out


def default_catalog(sdf_path: Path) -> Path:
    candidate = sdf_path.resolve().parent.parent / "tile_catalog.json"
    if not candidate.is_file():
        raise AutosearchError(
            f"no tile catalog for {str(sdf_path)!r}: looked for {str(candidate)!r}; pass the SubT tile_catalog.json with --catalog"
        )
    return candidate
