"""Import any supported world file, chosen by its suffix: ROS map_server ``.yaml``,
plain ``.png``/``.pgm`` images, SubT tile worlds ``.sdf``."""

from __future__ import annotations

import math
import os
from pathlib import Path

from toolkit.errors import AutosearchError
from toolkit.worldgen.world import World

SUFFIXES = (".yaml", ".yml", ".png", ".pgm", ".sdf")


def parse_pose(text: str | None) -> tuple[float, float, float] | None:
    """``"X,Y"`` or ``"X,Y,YAW"`` (metres, radians; finite) as (x, y, yaw); None stays None."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3):
        raise AutosearchError(f"--start {text!r} is not X,Y or X,Y,YAW (metres, radians)")
    if not all(math.isfinite(v) and abs(v) < 1e9 for v in values):
        raise AutosearchError(f"--start {text!r}: give finite numbers (metres within 1e9, yaw in radians)")
    return (values[0], values[1], values[2] if len(values) == 3 else 0.0)


def import_world(path: str | os.PathLike, resolution: float | None = None, name: str | None = None,
                 start: tuple[float, float, float] | None = None,
                 catalog: str | os.PathLike | None = None) -> World:
    """The world in ``path``.

    Args:
        resolution: target metres per cell of a ``.yaml`` map (default: its own) or a
            ``.sdf`` world (default 0.5, the paper's); metres per pixel of a plain image
            (required).
        name: world name (default: the file stem).
        start: preferred start (x, y, yaw) for maps and images.
        catalog: SubT tile catalog (default: beside the worlds folder).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.exists():
        raise AutosearchError(f"{str(path)!r} not found: check the path")
    if path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a folder: give a map .yaml, a .png/.pgm image or a SubT .sdf file")
    from toolkit.worldgen.constants import DEFAULT_RESOLUTION

    if suffix in (".yaml", ".yml"):
        from toolkit.worldgen.rosmap import import_ros_map

        return import_ros_map(path, resolution, name=name, start=start)
    if suffix in (".png", ".pgm"):
        from toolkit.worldgen.rosmap import import_image

        if resolution is None:
            raise AutosearchError(f"{str(path)!r} is a plain image: give its metres per pixel with --resolution")
        return import_image(path, resolution, name=name, start=start)
    if suffix == ".sdf":
        from toolkit.worldgen.subt import import_subt

        if start is not None:
            raise AutosearchError("--start is not used for SubT worlds: they start at the staging area")
        return import_subt(path, catalog, DEFAULT_RESOLUTION if resolution is None else resolution, name=name)
    raise AutosearchError(f"cannot import {str(path)!r}: give a map_server .yaml, a .png/.pgm image or a SubT .sdf")


def source_files(path: str | os.PathLike, catalog: str | os.PathLike | None = None) -> list[Path]:
    """Every file importing ``path`` reads (a map YAML's image; an .sdf's .dot and tile
    catalog), so that a command can refuse to write over one of them. Files that are
    missing or unparsable are left to the importer to report."""
    path = Path(path)
    files = [path]
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        import yaml

        try:
            image = yaml.safe_load(path.read_text()).get("image")
        except (OSError, UnicodeDecodeError, AttributeError, yaml.YAMLError):
            image = None
        if isinstance(image, str) and image.strip():
            files.append(path.parent / image)
    elif suffix == ".sdf":
        files.append(path.with_suffix(".dot"))
        files.append(Path(catalog) if catalog is not None else path.resolve().parent.parent / "tile_catalog.json")
    elif catalog is not None:
        files.append(Path(catalog))
    return files
