"""``WorldBank``: many worlds in one versioned HDF5 file.

Layout (format ``autosearch.worldbank``, version 2)::

    /                      attrs: format, format_version, index (JSON list, one entry
                           per world: its metadata (with its artifacts) plus
                           free/reachable area and grid checksum, so that listing
                           reads no grid)
    /worlds/000000/grid    uint8 (H, W), gzip-compressed, chunked
    /worlds/000000         attrs: meta (JSON, the same entry as in the index)
    ...

Arrays and JSON strings only, nothing pickled. No timestamps are stored, so the same
worlds give the same file bytes. Every write goes to a temporary file renamed over the
target, so an interrupted write leaves no file or the old one.

Version 2 added each world's ``artifacts`` (a JSON list of ``{"type", "x", "y"}`` in its
entry); version 1 banks still load, as worlds without artifacts.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import h5py

from toolkit.h5file import new_hdf5
from toolkit.rundir import locked
from toolkit.errors import AutosearchError
from toolkit.worldgen.world import World, check_name, grid_checksum

FORMAT = "autosearch.worldbank"
FORMAT_VERSION = 2
#: Versions this toolkit reads (1: before artifacts).
READ_VERSIONS = (1, 2)
_GZIP_LEVEL = 4
_CHUNK = 256


def _some(names: list[str], k: int = 8) -> str:
    """At most ``k`` names, then how many there are in all."""
    return ", ".join(names[:k]) + (f", ... ({len(names)} in all)" if len(names) > k else "")


def _entry(world: World) -> dict[str, Any]:
    entry = world.metadata()
    entry["free_area_m2"] = world.free_area_m2
    entry["reachable_area_m2"] = world.reachable_area_m2
    entry["checksum"] = world.checksum
    return entry


def _open(path: str | os.PathLike) -> h5py.File:
    """Open a bank for reading, checking that it is one and of our version."""
    path = Path(path)
    if path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a folder, not a world bank: give a .h5 file written by "
                              "'autosearch gen-worlds' or 'autosearch import-world'")
    if not path.is_file():
        raise AutosearchError(f"world bank {str(path)!r} not found: check the path, or create it with 'autosearch gen-worlds' or 'autosearch import-world'")
    try:
        fh = h5py.File(path, "r")
    except OSError:
        raise AutosearchError(f"{str(path)!r} is not a readable HDF5 file (truncated or another format): regenerate it") from None
    fmt = fh.attrs.get("format")
    version = fh.attrs.get("format_version")
    if fmt != FORMAT:
        fh.close()
        raise AutosearchError(f"{str(path)!r} is not an autosearch world bank (format {fmt!r}): give a file written by 'autosearch gen-worlds' or 'import-world'")
    if version not in READ_VERSIONS:
        fh.close()
        raise AutosearchError(
            f"{str(path)!r} is a world bank of format version {version}, this toolkit reads versions "
            f"{', '.join(map(str, READ_VERSIONS))}: regenerate it with this version of autosearch"
        )
    return fh


#: Index keys every entry needs, and what each must be (free and reachable areas and
#: the checksum are derived; a missing one only costs the listing its figure).
_ENTRY_KEYS = {"name": "a string", "kind": "a string", "shape": "[rows, cols]", "resolution": "a number",
               "origin": "[x, y]", "start": "[x, y, yaw]", "difficulty": "a number", "provenance": "a mapping"}


def _check_entry(entry: Any, i: int, path: str | os.PathLike) -> dict[str, Any]:
    """Index entry ``i`` if it has every key of the right type (a hand-edited or
    damaged index is refused here, in one line, not deep inside a command)."""
    where = f"world bank {str(path)!r}: index entry {i}"
    if not isinstance(entry, dict):
        raise AutosearchError(f"{where} is {type(entry).__name__}, not a mapping: the index is damaged or "
                              "hand-edited, regenerate the bank")
    missing = [k for k in _ENTRY_KEYS if k not in entry]
    if missing:
        raise AutosearchError(f"{where} lacks {', '.join(map(repr, missing))}: the index is damaged or hand-edited, "
                              "regenerate the bank")
    shape = entry["shape"]
    ok = {
        "name": isinstance(entry["name"], str),
        "kind": isinstance(entry["kind"], str),
        "shape": isinstance(shape, list) and len(shape) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in shape),
        "resolution": _is_number(entry["resolution"]),
        "origin": isinstance(entry["origin"], list) and len(entry["origin"]) == 2 and all(map(_is_number, entry["origin"])),
        "start": isinstance(entry["start"], list) and len(entry["start"]) == 3 and all(map(_is_number, entry["start"])),
        "difficulty": _is_number(entry["difficulty"]),
        "provenance": isinstance(entry["provenance"], dict),
    }
    bad = [k for k, good in ok.items() if not good]
    if bad:
        k = bad[0]
        raise AutosearchError(f"{where}: {k!r} must be {_ENTRY_KEYS[k]} (finite), got {entry[k]!r}: the index is "
                              "damaged or hand-edited, regenerate the bank")
    try:
        check_name(entry["name"])
    except AutosearchError as exc:
        raise AutosearchError(f"{where}: {exc}: regenerate the bank") from None
    for k in ("free_area_m2", "reachable_area_m2"):
        if k in entry and not _is_number(entry[k]):
            raise AutosearchError(f"{where}: {k!r} must be a number, got {entry[k]!r}: regenerate the bank")
    return entry


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _index(fh: h5py.File, path: str | os.PathLike) -> list[dict[str, Any]]:
    try:
        index = json.loads(fh.attrs["index"])
    except (KeyError, ValueError, TypeError):
        raise AutosearchError(f"world bank {str(path)!r} has a missing or damaged index: regenerate it") from None
    if not isinstance(index, list):
        raise AutosearchError(f"world bank {str(path)!r} has a damaged index (not a list of worlds): regenerate it")
    seen: set[str] = set()
    for i, entry in enumerate(index):
        name = _check_entry(entry, i, path)["name"]
        if name in seen:
            raise AutosearchError(f"world bank {str(path)!r} holds two worlds named {name!r}: the file is damaged or "
                                  "was edited by hand, regenerate it")
        seen.add(name)
    return index


def _read_world(fh: h5py.File, key: str, path: str | os.PathLike) -> World:
    try:
        group = fh["worlds"][key]
        meta = json.loads(group.attrs["meta"])
        grid = group["grid"][()]
    except (KeyError, ValueError, OSError, TypeError):
        raise AutosearchError(f"world bank {str(path)!r}: world {key} is missing or damaged: regenerate the bank") from None
    meta = _check_entry(meta, int(key), path)
    if grid_checksum(grid) != meta.get("checksum"):
        raise AutosearchError(f"world bank {str(path)!r}: grid of world {meta['name']!r} does not match its checksum: the file is damaged, regenerate it")
    try:
        return World(
            grid=grid,
            resolution=meta["resolution"],
            origin=tuple(meta["origin"]),
            start=tuple(meta["start"]),
            name=meta["name"],
            kind=meta["kind"],
            difficulty=meta["difficulty"],
            split=meta.get("split", ""),
            provenance=meta["provenance"],
            artifacts=meta.get("artifacts", ()),  # version 1 banks have none
        )
    except AutosearchError as exc:
        raise AutosearchError(f"world bank {str(path)!r}, world {key}: {exc} (the file is damaged or was edited "
                              "by hand: regenerate the bank)") from None


class WorldBank(Sequence[World]):
    """An ordered collection of uniquely named worlds, held in memory.

    Build one from worlds, or ``WorldBank.load(path)``; ``save(path)`` writes it.
    Index by position or by name.
    """

    def __init__(self, worlds: Iterable[World] = ()):
        self._worlds: list[World] = []
        self._by_name: dict[str, int] = {}
        for world in worlds:
            self.add(world)

    def add(self, world: World) -> None:
        """Append ``world``; its name must be new to the bank."""
        if world.name in self._by_name:
            raise AutosearchError(f"a world named {world.name!r} is already in the bank: give the new world another "
                                  "name (import-world --name)")
        self._by_name[world.name] = len(self._worlds)
        self._worlds.append(world)

    def __len__(self) -> int:
        return len(self._worlds)

    def __getitem__(self, key):  # type: ignore[override]
        if isinstance(key, str):
            if key not in self._by_name:
                raise AutosearchError(f"no world named {key!r} in the bank; it holds: {_some(self.names)}")
            return self._worlds[self._by_name[key]]
        return self._worlds[key]

    def __iter__(self) -> Iterator[World]:
        return iter(self._worlds)

    @property
    def names(self) -> list[str]:
        return [w.name for w in self._worlds]

    # --- files ---------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> None:
        """Write the bank to ``path`` atomically (replacing any file there), holding
        the bank's lock (see ``append_to``)."""
        with locked(path):
            self._save(path)

    def _save(self, path: str | os.PathLike) -> None:
        size = sum(w.grid.size for w in self._worlds) + (1 << 20)  # at most, before compression
        # libver pinned so the same worlds give the same bytes across h5py builds.
        with new_hdf5(path, size, "writing the world bank", libver=("earliest", "v110"), track_order=False) as fh:
            fh.attrs["format"] = FORMAT
            fh.attrs["format_version"] = FORMAT_VERSION
            entries = [_entry(w) for w in self._worlds]
            fh.attrs["index"] = json.dumps(entries, sort_keys=True)
            worlds = fh.create_group("worlds")
            for i, (world, entry) in enumerate(zip(self._worlds, entries)):
                group = worlds.create_group(f"{i:06d}")
                group.attrs["meta"] = json.dumps(entry, sort_keys=True)
                h, w = world.shape
                group.create_dataset(
                    "grid",
                    data=world.grid,
                    chunks=(min(h, _CHUNK), min(w, _CHUNK)),
                    compression="gzip",
                    compression_opts=_GZIP_LEVEL,
                    shuffle=False,
                    track_times=False,
                )

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        names: Sequence[str] | None = None,
        split: str | None = None,
    ) -> WorldBank:
        """Read worlds from a bank file: all, the given ``names`` (in that order), or
        those of one ``split``."""
        with _open(path) as fh:
            index = _index(fh, path)
            keys = {e["name"]: f"{i:06d}" for i, e in enumerate(index)}
            if names is not None:
                missing = [n for n in names if n not in keys]
                if missing:
                    raise AutosearchError(
                        f"world(s) {', '.join(map(repr, missing))} not in {str(path)!r}; it holds: {_some(list(keys))} "
                        f"(list them with 'autosearch worlds {path}')"
                    )
                chosen = list(names)
            else:
                chosen = [e["name"] for e in index if split is None or e.get("split", "") == split]
            return cls(_read_world(fh, keys[n], path) for n in chosen)

    @staticmethod
    def index(path: str | os.PathLike) -> list[dict[str, Any]]:
        """Metadata of every world in a bank file, without reading any grid."""
        with _open(path) as fh:
            return _index(fh, path)

    @classmethod
    def append_to(cls, path: str | os.PathLike, worlds: Iterable[World]) -> WorldBank:
        """Add ``worlds`` to the bank at ``path`` (created if missing) and return the
        whole bank. The old file stays intact until the new one is complete. Holds the
        bank's lock from reading to renaming, so concurrent appends take turns and each
        sees the worlds the others added."""
        with locked(path):
            bank = cls.load(path) if Path(path).exists() else cls()
            for world in worlds:
                bank.add(world)
            bank._save(path)
        return bank

