"""``DatasetWriter``: write a dataset folder episode by episode, so that every finished
episode survives the process being killed at any moment.

HDF5 is not safe to append to in place: a process killed while it adds objects can
leave the superblock, B-trees or heaps half-written and the whole file unreadable. So
nothing that readers see is ever modified in place:

1. each flush writes its episodes into a new file ``data/parts/part_NNNNNN.h5``
   (temp file, fsync, rename);
2. ``main_data.hdf5`` is rewritten (temp + rename) as a small file of HDF5 external
   links ``episode_k -> parts/part_NNNNNN.h5:/episode_k``, which h5py, and so Minari,
   follow transparently;
3. ``metadata.json`` is rewritten (temp + rename) with the new totals: it is the commit.

A kill between 2 and 3 leaves episodes past ``total_episodes`` in main_data.hdf5; they
are complete, readers ignore them and ``validate`` notes them. ``finish`` copies every
episode, in the order of the run (``episode_index``), into one self-contained
``main_data.hdf5`` (raw chunks, no recompression), renames it into place and removes
``parts/``.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.episode import Episode
from toolkit.dataset.files import DatasetFiles, write_json_atomic
from toolkit.errors import AutosearchError
from toolkit.rundir import atomic_path, check_output

#: gzip levels, measured on 1000-step CFE episodes: level 4 for float arrays (the LiDAR
#: scans: 104 B per transition; level 6 saves 1 % and writes 30 % slower); level 6 for
#: the uint8 crop codes, which then take 54 B per transition instead of 78 B at level 4
#: and inflate 30 % faster (500k vs 390k transitions/s; reads are bound by inflating),
#: while deflating at 57k transitions/s, far above what the planner produces.
GZIP_LEVEL = 4
GZIP_LEVEL_CODES = 6
#: Largest chunk: one chunk holds a whole episode unless it would exceed this.
CHUNK_BYTES = 4 << 20
#: The HDF5 1.10 file format: datasets of one chunk need no chunk B-tree, which saves
#: 17 % (37 B per transition on 1000-step episodes, 2.6 kB per array) over the 1.8
#: format; readable by HDF5 >= 1.10 (2017), so by every h5py that Minari 0.5 accepts.
#: Its "open for writing" superblock flag never strands a reader: files are written
#: under a temporary name and renamed only once closed.
LIBVER = ("v110", "v110")


def chunk_shape(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """Rows of one episode per chunk: all of them, unless that exceeds CHUNK_BYTES."""
    row = max(1, int(np.prod(shape[1:], dtype=np.int64)) * itemsize)
    return (max(1, min(shape[0], CHUNK_BYTES // row)), *shape[1:])


def write_episode(group: h5py.Group, episode: Episode, episode_id: int) -> None:
    """Write ``episode`` into an empty ``group`` as ``episode_<episode_id>``."""
    n = len(episode)
    if n < 1:
        raise AutosearchError("an episode must have at least one step")
    group.attrs["id"] = int(episode_id)
    group.attrs["total_steps"] = n
    for key, value in episode.attrs.items():
        group.attrs[key] = value
    group.create_group("observations")
    group.create_group("infos")  # always present: Minari's episode printing needs it
    for path, arr in episode.arrays().items():
        create_array(group, path, arr)


def create_array(group: h5py.Group, path: str, arr: np.ndarray) -> h5py.Dataset:
    """One episode array: gzip, byte shuffle for multi-byte types, Fletcher-32 checksums
    (a damaged chunk fails to read instead of returning wrong numbers), no timestamps."""
    arr = np.ascontiguousarray(arr)
    return group.create_dataset(
        path, data=arr, chunks=chunk_shape(arr.shape, arr.dtype.itemsize), compression="gzip",
        compression_opts=GZIP_LEVEL_CODES if arr.dtype == np.uint8 else GZIP_LEVEL,
        shuffle=arr.dtype.itemsize > 1, fletcher32=True, track_times=False,
    )


def is_dataset(path: Path) -> bool:
    """True for a dataset folder (what ``--force`` may replace)."""
    return (path / schema.DATA_DIR / schema.METADATA_FILE).is_file()


def check_folder(path: str | os.PathLike, force: bool, inputs=()) -> Path:
    """Every refusal for a dataset folder to be created at ``path`` (changes nothing):
    an existing one only with ``force``, and never a folder that is not a dataset."""
    return check_output(path, force=force, inputs=inputs, replaceable=is_dataset, what="dataset folder")


def prepare_folder(path: str | os.PathLike, force: bool) -> DatasetFiles:
    """An empty dataset folder at ``path`` (an old dataset there is deleted with ``force``)."""
    root = check_folder(path, force)
    if root.exists() and any(root.iterdir()):
        shutil.rmtree(root)
    files = DatasetFiles(root)
    files.parts.mkdir(parents=True, exist_ok=True)
    return files


class DatasetWriter:
    """Create a dataset folder and add episodes to it.

    Args:
        path: the dataset folder to create.
        metadata: the dataset's metadata except the totals (see ``build_metadata``).
        force: replace an existing dataset folder.

    ``add(episodes)`` flushes (one part file, links, metadata); ``finish()`` marks the
    collection complete and consolidates into one file.
    """

    def __init__(self, path: str | os.PathLike, metadata: dict[str, Any], force: bool = False):
        self.files = prepare_folder(path, force)
        self.metadata = dict(metadata)
        self.total_steps = 0
        self._links: list[str] = []  # part file of episode k
        self._part_bytes = 0
        self._write_main()
        self._commit()

    @property
    def total_episodes(self) -> int:
        return len(self._links)

    def add(self, episodes: Sequence[Episode]) -> list[int]:
        """Write ``episodes`` and commit them; return their ids."""
        if not episodes:
            return []
        first = self.total_episodes
        ids = list(range(first, first + len(episodes)))
        part = f"part_{len(set(self._links)):06d}.h5"
        with atomic_path(self.files.parts / part) as tmp:
            with h5py.File(tmp, "w", libver=LIBVER) as fh:
                for episode, k in zip(episodes, ids):
                    write_episode(fh.create_group(f"episode_{k}"), episode, k)
        self._links.extend([part] * len(episodes))
        self._part_bytes += (self.files.parts / part).stat().st_size
        self.total_steps += sum(len(e) for e in episodes)
        self._write_main()
        self._commit()
        return ids

    def finish(self, consolidate: bool = True, **collection: Any) -> None:
        """Record ``collection`` updates (e.g. ``complete=True``) and, with
        ``consolidate``, make main_data.hdf5 self-contained."""
        self.metadata["collection"] = {**self.metadata.get("collection", {}), **collection}
        if consolidate:
            consolidate_links(self.files, self.total_episodes)
            self._part_bytes = 0
        self._commit()

    # --- internals -------------------------------------------------------------------
    def _write_main(self) -> None:
        with atomic_path(self.files.main) as tmp:
            with h5py.File(tmp, "w", libver=LIBVER) as fh:
                for k, part in enumerate(self._links):
                    fh[f"episode_{k}"] = h5py.ExternalLink(f"{schema.PARTS_DIR}/{part}", f"/episode_{k}")

    def _commit(self) -> None:
        meta = self.metadata
        meta["total_episodes"] = self.total_episodes
        meta["total_steps"] = self.total_steps
        # the size as Minari counts it (data/ in MB), kept up to date without a directory walk
        meta["dataset_size"] = round((self._part_bytes + self.files.main.stat().st_size) / 1e6, 1)
        write_json_atomic(self.files.metadata, meta)


def copy_episodes(src: h5py.File, pairs: Sequence[tuple[str, int]], dst: h5py.File) -> None:
    """Copy groups ``src[name]`` to ``dst['episode_<k>']`` (raw chunks, not recompressed),
    setting their ``id`` attribute to k."""
    for name, k in pairs:
        src.copy(src[name], dst, name=f"episode_{k}")
        dst[f"episode_{k}"].attrs["id"] = k


def consolidate_links(files: DatasetFiles, total_episodes: int) -> None:
    """Replace a main_data.hdf5 of external links by one holding the episodes, in the
    order of their ``episode_index`` (the order of the run, whatever the order they
    finished in), then remove the part files."""
    with h5py.File(files.main, "r") as src, atomic_path(files.main) as tmp:
        names = [f"episode_{k}" for k in range(total_episodes)]
        names.sort(key=lambda name: int(src[name].attrs.get("episode_index", -1)))
        with h5py.File(tmp, "w", libver=LIBVER) as dst:
            copy_episodes(src, [(name, k) for k, name in enumerate(names)], dst)
    shutil.rmtree(files.parts, ignore_errors=True)
