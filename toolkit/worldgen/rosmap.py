"""Importers for ROS map_server maps (YAML + PGM/PNG) and plain images.

Pixel interpretation follows map_server: a pixel's channels are averaged to x in
[0, 255]; occupancy p = (255 - x) / 255, or x / 255 when ``negate`` is set; p above
``occupied_thresh`` is occupied, below ``free_thresh`` free, in between unknown.
``mode``:

- ``trinary`` (default) and ``scale``: as above. Scale's in-between values are partial
  occupancy: for a binary ground truth they count as occupied, like unknown. In scale
  mode a pixel with alpha below 255 is unknown.
- ``raw``: the pixel value is the occupancy in percent (0 free ... 100 occupied, 255
  unknown); p = x / 100, with the same thresholds.

Unknown cells become occupied: the robot must not plan or be scored through space no
sensor saw. Images are flipped once, on reading: the top image row is the highest y.

Resampling to a target resolution is conservative: a target cell is occupied if any
source pixel overlapping it is occupied, or if it reaches past the edge of the image.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

from toolkit.errors import AutosearchError
from toolkit.provenance import file_sha256
from toolkit.worldgen.constants import (
    FREE,
    GRID_DTYPE,
    MAX_GRID_CELLS_PER_SIDE,
    MAX_IMAGE_PIXELS,
    OCCUPIED,
)
from toolkit.worldgen.world import World, check_point, check_resolution, default_start, nearest_start

_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_MODES = ("trinary", "scale", "raw")
#: Thresholds map_server's documentation suggests; used for plain images.
DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196


def read_image(
    path: str | os.PathLike, src_res: float, dst_res: float | None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a PGM/PNG as (grey float64 (H, W) in [0, 255], alpha or None), top row first.

    From the header, before any pixel is decoded, the image is checked against
    ``MAX_IMAGE_PIXELS`` and the grid it becomes at ``dst_res`` (None: ``src_res``)
    against ``MAX_GRID_CELLS_PER_SIDE``.
    """
    path = Path(path)
    if path.is_dir():
        raise AutosearchError(f"image {str(path)!r} is a folder: give a PGM or PNG file (a map YAML's 'image' is relative to the YAML)")
    if not path.is_file():
        raise AutosearchError(f"image {str(path)!r} not found: check the path (a map YAML's 'image' is relative to the YAML)")
    bomb_limit = Image.MAX_IMAGE_PIXELS
    try:
        Image.MAX_IMAGE_PIXELS = None  # our own, lower limit is checked below, from the header
        with Image.open(path) as img:
            w, h = img.size
            if w * h > MAX_IMAGE_PIXELS:
                raise AutosearchError(
                    f"image {str(path)!r} is {w}x{h} pixels, over the limit of {MAX_IMAGE_PIXELS:,}: "
                    "crop or downscale it first"
                )
            res = src_res if dst_res is None else dst_res
            check_grid_size(int(math.ceil(h * src_res / res - 1e-9)), int(math.ceil(w * src_res / res - 1e-9)), res)
            img.load()
            arr = np.asarray(img)
            mode = img.mode
    except AutosearchError:
        raise
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise AutosearchError(f"cannot read image {str(path)!r} ({exc}): is it a complete PGM or PNG file?") from None
    finally:
        Image.MAX_IMAGE_PIXELS = bomb_limit
    if arr.ndim == 2:
        grey = arr.astype(np.float64)
        if mode in ("I", "I;16", "I;16B"):  # 16-bit PGM: scale to 8-bit levels
            grey = grey * (255.0 / max(float(arr.max()), 1.0)) if arr.max() > 255 else grey
        return grey, None
    channels = arr.shape[2]
    alpha = arr[..., -1].astype(np.float64) if channels in (2, 4) else None
    colour = arr[..., : channels - 1] if alpha is not None else arr
    return colour.astype(np.float64).mean(axis=2), alpha


def classify(
    grey: np.ndarray,
    alpha: np.ndarray | None,
    *,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: str = "trinary",
) -> np.ndarray:
    """Bool (H, W), True where the pixel is free (below ``free_thresh``)."""
    if mode == "raw":
        p = grey / 100.0
        return (p < free_thresh) & (grey <= 100)
    p = grey / 255.0 if negate else (255.0 - grey) / 255.0
    free = p < free_thresh
    if mode == "scale" and alpha is not None:
        free &= alpha >= 255
    return free


def _block_any(occ: np.ndarray, axis: int, src_res: float, dst_res: float, n_dst: int) -> np.ndarray:
    """Along ``axis``: target cell j is True if any source cell overlapping
    [j * dst_res, (j + 1) * dst_res) is True, or if that span passes the source edge."""
    n_src = occ.shape[axis]
    ratio = dst_res / src_res
    eps = 1e-9
    j = np.arange(n_dst)
    start = np.floor(j * ratio + eps).astype(np.int64)
    stop = np.ceil((j + 1) * ratio - eps).astype(np.int64)
    past_edge = stop > n_src
    start = np.minimum(start, n_src)
    stop = np.minimum(stop, n_src)
    cs = np.cumsum(occ, axis=axis, dtype=np.int64)
    cs = np.concatenate([np.zeros_like(np.take(cs, [0], axis=axis)), cs], axis=axis)
    count = np.take(cs, stop, axis=axis) - np.take(cs, start, axis=axis)
    hit = count > 0
    shape = [1, 1]
    shape[axis] = n_dst
    return hit | past_edge.reshape(shape)


def resample_conservative(occupied: np.ndarray, src_res: float, dst_res: float) -> np.ndarray:
    """Resample a bool occupancy grid (row 0 = lowest y) from ``src_res`` to ``dst_res``
    metres per cell keeping the lower-left corner; occupied wins (see module doc)."""
    if math.isclose(src_res, dst_res, rel_tol=1e-9):
        return occupied.copy()
    rows = int(math.ceil(occupied.shape[0] * src_res / dst_res - 1e-9))
    cols = int(math.ceil(occupied.shape[1] * src_res / dst_res - 1e-9))
    check_grid_size(rows, cols, dst_res)
    tmp = _block_any(occupied, 1, src_res, dst_res, cols)
    return _block_any(tmp, 0, src_res, dst_res, rows)


def check_grid_size(rows: int, cols: int, resolution: float) -> None:
    """Refuse a grid larger than the limit before it is allocated."""
    if max(rows, cols) > MAX_GRID_CELLS_PER_SIDE:
        raise AutosearchError(
            f"a grid of {rows}x{cols} cells at {resolution} m exceeds the limit of {MAX_GRID_CELLS_PER_SIDE} "
            "cells per side: choose a coarser --resolution"
        )


def _positive(value: Any, key: str, where: str, fix: str = "fix the YAML") -> float:
    """A resolution (metres per cell or pixel) in the range a world may have."""
    try:
        return check_resolution(value, f"{where}: '{key}'")
    except AutosearchError as exc:
        raise AutosearchError(f"{exc}: {fix}") from None


def _fraction(value: Any, key: str, where: str) -> float:
    """A threshold in [0, 1] (a number, not a string or a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise AutosearchError(f"{where}: '{key}' must be a number in [0, 1], got {value!r}: fix the YAML")
    return float(value)


def _flag(value: Any, key: str, where: str) -> bool:
    """map_server's 0/1 flags (YAML true/false too)."""
    if value not in (0, 1) or isinstance(value, float):
        raise AutosearchError(f"{where}: '{key}' must be 0 or 1, got {value!r}: fix the YAML")
    return bool(value)


def _grid_world(
    free_top_first: np.ndarray,
    src_res: float,
    resolution: float | None,
    origin: tuple[float, float],
    start: tuple[float, float, float] | None,
    preferred: tuple[float, float, float],
    **fields: Any,
) -> World:
    occupied = np.flipud(~free_top_first)  # the one flip: image top row = highest y
    dst_res = src_res if resolution is None else resolution
    occupied = resample_conservative(occupied, src_res, dst_res)
    grid = np.where(occupied, OCCUPIED, FREE).astype(GRID_DTYPE)
    if start is not None:  # the user's choice wins: only moved to room for the robot
        pose = nearest_start(grid, dst_res, origin, *start)
    else:
        pose = default_start(grid, dst_res, origin, *preferred)
    return World(grid=grid, resolution=dst_res, origin=origin, start=pose, **fields)


def import_ros_map(
    yaml_path: str | os.PathLike,
    resolution: float | None = None,
    name: str | None = None,
    start: tuple[float, float, float] | None = None,
) -> World:
    """Import a ROS map_server map.

    Args:
        yaml_path: the map's YAML file; its ``image`` is read relative to it.
        resolution: target metres per cell, or None to keep the map's own.
        name: world name; default the YAML's stem.
        start: start pose, moved to the nearest cell with room for the robot; default:
            in the largest region the robot can reach, nearest the map frame's origin
            (0, 0), where SLAM maps begin (``world.default_start``).
    """
    yaml_path = Path(yaml_path)
    where = f"map {str(yaml_path)!r}"
    if not yaml_path.is_file():
        raise AutosearchError(f"{where} not found: check the path")
    try:
        meta = yaml.safe_load(yaml_path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise AutosearchError(f"{where} is not valid YAML ({type(exc).__name__}): fix the file") from None
    if not isinstance(meta, dict):
        raise AutosearchError(f"{where} is not a map_server YAML (expected keys {', '.join(_REQUIRED_KEYS)})")
    missing = [k for k in _REQUIRED_KEYS if k not in meta]
    if missing:
        raise AutosearchError(f"{where} lacks the key(s) {', '.join(missing)}: add them (see the ROS map_server format)")
    src_res = _positive(meta["resolution"], "resolution", where)
    if resolution is not None:
        resolution = _positive(resolution, "target resolution", "--resolution", "give another --resolution")
    origin = meta["origin"]
    if not (isinstance(origin, list) and len(origin) in (2, 3)):
        raise AutosearchError(f"{where}: 'origin' must be [x, y, yaw], got {origin!r}")
    origin = list(check_point(origin, f"{where}: 'origin' [x, y, yaw]", len(origin)))
    mode = meta.get("mode", "trinary")
    if mode not in _MODES:
        raise AutosearchError(f"{where}: unknown mode {mode!r}; use one of {', '.join(_MODES)}")
    occ_t = _fraction(meta["occupied_thresh"], "occupied_thresh", where)
    free_t = _fraction(meta["free_thresh"], "free_thresh", where)
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise AutosearchError(f"{where}: need 0 <= free_thresh <= occupied_thresh <= 1, got {free_t} and {occ_t}")
    negate = _flag(meta["negate"], "negate", where)
    if not isinstance(meta["image"], str) or not meta["image"].strip():
        raise AutosearchError(f"{where}: 'image' must be a file name (relative to the YAML), got {meta['image']!r}")
    image_path = yaml_path.parent / meta["image"]
    grey, alpha = read_image(image_path, src_res, resolution)
    free = classify(grey, alpha, negate=negate, occupied_thresh=occ_t, free_thresh=free_t, mode=mode)
    approximate = ["unknown cells counted as occupied"]
    yaw = float(origin[2]) if len(origin) == 3 else 0.0
    if yaw != 0.0:
        approximate.append(f"origin yaw {yaw} rad ignored (as most of ROS does)")
    if resolution is not None and not math.isclose(resolution, src_res):
        approximate.append(f"resampled conservatively from {src_res} m to {resolution} m")
    provenance = {
        "importer": "rosmap",
        "source": yaml_path.name,
        "image": image_path.name,
        "sha256": file_sha256(yaml_path),
        "image_sha256": file_sha256(image_path),
        "source_resolution": src_res,
        "source_shape": list(grey.shape),
        "mode": mode,
        "approximate": approximate,
    }
    return _grid_world(
        free,
        src_res,
        resolution,
        (float(origin[0]), float(origin[1])),
        start,
        (0.0, 0.0, 0.0),
        name=name or yaml_path.stem,
        kind="rosmap",
        provenance=provenance,
    )


def import_image(
    image_path: str | os.PathLike,
    resolution: float,
    name: str | None = None,
    start: tuple[float, float, float] | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
) -> World:
    """Import a plain PNG/PGM: light pixels free, dark occupied (map_server's default
    thresholds), ``resolution`` metres per pixel; the world keeps that resolution.
    Default start: in the largest region the robot can reach, nearest the image
    centre."""
    image_path = Path(image_path)
    if resolution is None:
        raise AutosearchError(f"image {str(image_path)!r}: a plain image needs --resolution (metres per pixel)")
    res = _positive(resolution, "resolution", f"image {str(image_path)!r}", "give its metres per pixel with --resolution")
    grey, alpha = read_image(image_path, res, None)
    free = classify(grey, alpha, negate=False, occupied_thresh=DEFAULT_OCCUPIED_THRESH, free_thresh=DEFAULT_FREE_THRESH)
    h, w = grey.shape
    centre = (origin[0] + w * res / 2, origin[1] + h * res / 2, 0.0)
    provenance = {
        "importer": "image",
        "source": image_path.name,
        "sha256": file_sha256(image_path),
        "source_resolution": res,
        "source_shape": list(grey.shape),
        "approximate": ["pixels classified with map_server's default thresholds"],
    }
    return _grid_world(free, res, None, origin, start, centre, name=name or image_path.stem, kind="image",
                       provenance=provenance)

