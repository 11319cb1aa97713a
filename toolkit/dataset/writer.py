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

Every HDF5 file is built in memory and written with plain file I/O
(``toolkit.h5file.new_hdf5``), so a full disk fails one write cleanly: the committed
episodes stay, no temporary file is left, and ``DatasetWriter.resume`` continues the
collection later. A writer that replaces an existing dataset builds the new one in a
temporary folder beside it and swaps it in only when complete.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.episode import Episode
from toolkit.dataset.files import DatasetFiles, load_metadata, locate, write_json_atomic
from toolkit.errors import AutosearchError
from toolkit.h5file import new_hdf5
from toolkit.rundir import check_output, replace_dir

#: gzip levels, chosen on 1000-step CFE episodes: level 4 for float arrays (level 6
#: saves little there and writes slower); level 6 for the uint8 crop codes, which it
#: makes smaller and faster to inflate (reads are bound by inflating), while deflating
#: far faster than the planner produces. The measurements:
#: docs/results/2026-12-13-dataset-size-and-speed.md.
GZIP_LEVEL = 4
GZIP_LEVEL_CODES = 6
#: Largest chunk: one chunk holds a whole episode unless it would exceed this.
CHUNK_BYTES = 4 << 20
#: The HDF5 1.10 file format: datasets of one chunk need no chunk B-tree, which makes
#: files smaller than the 1.8 format (docs/results/2026-12-13-dataset-size-and-speed.md);
#: readable by HDF5 >= 1.10 (2017), so by every h5py that Minari 0.5 accepts.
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


def check_folder(path: str | os.PathLike, force: bool, inputs=(), resume: bool | None = None) -> Path:
    """Every refusal for a dataset folder to be created at ``path`` (it creates the
    missing parent folders, nothing else):
    an existing one only with ``force`` (or continued with ``resume``; None: the
    command cannot resume), and never a folder that is not a dataset."""
    if force and resume:
        raise AutosearchError("give --force (start over) or --resume (continue), not both")
    hint = "" if resume is None else " (or --resume to continue an interrupted collection)"
    root = check_output(path, force=force, inputs=inputs, replaceable=is_dataset, what="dataset folder",
                        append=bool(resume), hint=hint)
    if resume and root.exists() and any(root.iterdir()) and not is_dataset(root):
        raise AutosearchError(f"{str(root)!r} is not a dataset folder: there is no collection to resume in it")
    return root


def _write_failed(exc: OSError, where: Path, kept: str) -> AutosearchError:
    what = f"{exc.strerror or exc}" + (f" ({exc.filename})" if exc.filename else "")
    return AutosearchError(f"cannot write the dataset at {str(where)!r}: {what}; {kept}")


def _part_number(name: str) -> int | None:
    m = re.fullmatch(r"part_(\d+)\.h5", name)
    return int(m[1]) if m else None


class DatasetWriter:
    """Create a dataset folder and add episodes to it.

    Args:
        path: the dataset folder to create (absent or empty).
        metadata: the dataset's metadata except the totals (see ``build_metadata``).
        force: replace an existing dataset folder. The new dataset is then built in a
            temporary folder beside it and swapped in by ``finish``: until then, and
            if the collection fails or is interrupted (``abort``), the old one stays.

    ``add(episodes)`` flushes (one part file, links, metadata); ``finish()`` marks the
    collection complete and consolidates into one file. ``DatasetWriter.resume(path)``
    continues an interrupted collection from its committed episodes. A failing write
    (a full disk) raises ``AutosearchError`` and leaves the committed episodes as they
    were, with no temporary file.
    """

    def __init__(self, path: str | os.PathLike, metadata: dict[str, Any] | None, force: bool = False,
                 _resume: bool = False):
        path = check_folder(path, force, resume=_resume or None)
        self.path = path
        self._replacing = force and path.exists() and any(path.iterdir())
        self._created = not path.exists()
        self.metadata = dict(metadata or {})
        self.total_steps = 0
        self._links: list[str] = []  # part file of episode k
        self._part_bytes = 0
        self._next_part = 0
        if _resume:
            self.files = DatasetFiles(path)
            return
        if self._replacing:
            tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private
            self.files = DatasetFiles(tmp)
        else:
            path.mkdir(exist_ok=True)
            self.files = DatasetFiles(path)
        try:
            self.files.parts.mkdir(parents=True, exist_ok=True)
            self._write_main()
            self._commit()
        except OSError as exc:
            self.abort()
            raise _write_failed(exc, path, "nothing was collected") from None

    @property
    def total_episodes(self) -> int:
        return len(self._links)

    @property
    def replacing(self) -> bool:
        """True while building a dataset that replaces an existing one (``force``)."""
        return self._replacing

    @classmethod
    def resume(cls, path: str | os.PathLike, note: dict[str, Any] | None = None) -> DatasetWriter:
        """A writer that continues the interrupted collection at ``path``: its committed
        episodes (``total_episodes`` in the metadata) stay, in place; anything past them
        (flushed but never committed) is dropped. ``note`` is appended to the
        metadata's ``collection.resumed`` list."""
        files = locate(path)
        meta = load_metadata(files)
        where = str(files.root)
        total, steps = meta.get("total_episodes"), meta.get("total_steps")
        if not (isinstance(total, int) and isinstance(steps, int) and total >= 0 and steps >= 0):
            raise AutosearchError(f"{where!r}: metadata total_episodes / total_steps are damaged: cannot resume, "
                                  "collect it again with --force")
        self = cls(files.root, meta, _resume=True)
        self.total_steps = steps
        names = {p.name for p in files.parts.iterdir()} if files.parts.is_dir() else set()
        numbers = [n for n in map(_part_number, names) if n is not None]
        self._next_part = max(numbers) + 1 if numbers else 0
        links: list[str | None] = []
        try:
            with h5py.File(files.main, "r") as fh:
                for k in range(total):
                    link = fh.get(f"episode_{k}", getlink=True)
                    if isinstance(link, h5py.ExternalLink):
                        part = schema.part_of_link(link.filename)
                        if part is None or part not in names:
                            raise AutosearchError(f"{where!r}: episode_{k} links to {link.filename!r}, not to a part "
                                                  "file of this dataset: cannot resume, collect it again with --force")
                        links.append(part)
                    elif isinstance(link, h5py.HardLink):
                        links.append(None)  # already in main_data.hdf5 (consolidated)
                    else:
                        raise AutosearchError(f"{where!r}: episode_{k} is missing from main_data.hdf5: cannot "
                                              "resume, collect it again with --force")
        except OSError:
            raise AutosearchError(f"{str(files.main)!r} is not readable (truncated or half-written): cannot resume, "
                                  "collect it again with --force") from None
        if None in links:
            # a consolidated main file (killed before the final commit): it becomes a part
            part = f"part_{self._next_part:06d}.h5"
            self._next_part += 1
            files.parts.mkdir(exist_ok=True)
            os.replace(files.main, files.parts / part)
            links = [part if p is None else p for p in links]
        files.parts.mkdir(exist_ok=True)
        self._links = links  # type: ignore[assignment]
        self._part_bytes = sum((files.parts / p).stat().st_size for p in set(links))
        collection = dict(self.metadata.get("collection") or {})
        collection["resumed"] = [*collection.get("resumed", []), {**(note or {}), "committed_before": total}]
        self.metadata["collection"] = collection
        try:
            self._write_main()
            self._commit()
        except OSError as exc:
            raise _write_failed(exc, files.root, f"its {total} committed episodes are kept") from None
        return self

    def committed_indices(self) -> list[int]:
        """``episode_index`` of every committed episode (the run's episode numbers)."""
        with h5py.File(self.files.main, "r") as fh:
            return [int(fh[f"episode_{k}"].attrs.get("episode_index", -1)) for k in range(self.total_episodes)]

    def add(self, episodes: Sequence[Episode]) -> list[int]:
        """Write ``episodes`` and commit them; return their ids."""
        if not episodes:
            return []
        first = self.total_episodes
        ids = list(range(first, first + len(episodes)))
        part = f"part_{self._next_part:06d}.h5"
        size = sum(sum(a.nbytes for a in e.arrays().values()) for e in episodes) + (1 << 20)
        try:
            with new_hdf5(self.files.parts / part, size, "writing episodes", libver=LIBVER) as fh:
                for episode, k in zip(episodes, ids):
                    write_episode(fh.create_group(f"episode_{k}"), episode, k)
            self._next_part += 1
            self._links.extend([part] * len(episodes))
            self._part_bytes += (self.files.parts / part).stat().st_size
            self.total_steps += sum(len(e) for e in episodes)
            self._write_main()
            self._commit()
        except OSError as exc:
            committed = self._committed_on_disk()
            self._links = self._links[:committed]
            raise _write_failed(exc, self.path, self._after_failure(committed)) from None
        return ids

    def finish(self, consolidate: bool = True, **collection: Any) -> None:
        """Record ``collection`` updates (e.g. ``complete=True``) and, with
        ``consolidate``, make main_data.hdf5 self-contained; a replacing writer then
        swaps the new dataset in."""
        try:
            if consolidate:
                consolidate_links(self.files, self.total_episodes, self._part_bytes)
                self._part_bytes = 0
            self.metadata["collection"] = {**self.metadata.get("collection", {}), **collection}
            self._commit()
        except OSError as exc:
            raise _write_failed(exc, self.path, self._after_failure(self.total_episodes)) from None
        if self._replacing:
            replace_dir(self.files.root, self.path)
            self.files = DatasetFiles(self.path)
            self._replacing = False

    def abort(self) -> None:
        """Give up: a replacing writer removes its new dataset (the old one stays), and
        one that made its folder and committed nothing removes it (an empty dataset would
        only stand in the way of the next try); any other keeps what it committed."""
        if self._replacing or self._created and not self._links:
            shutil.rmtree(self.files.root, ignore_errors=True)

    # --- internals -------------------------------------------------------------------
    def _after_failure(self, committed: int) -> str:
        """What a failed write left (a replacing writer removes its new dataset)."""
        if self._replacing:
            shutil.rmtree(self.files.root, ignore_errors=True)
            return "the dataset that was there is left as it was"
        return (f"its {committed} committed episode(s) are kept: free some space, then continue with the same "
                "command and --resume")

    def _committed_on_disk(self) -> int:
        try:
            return int(json.loads(self.files.metadata.read_text())["total_episodes"])
        except (OSError, ValueError, KeyError, TypeError):
            return 0

    def _write_main(self) -> None:
        with new_hdf5(self.files.main, 1 << 20, "writing main_data.hdf5", libver=LIBVER) as fh:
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


def consolidate_links(files: DatasetFiles, total_episodes: int, size_hint: int = 0) -> None:
    """Replace a main_data.hdf5 of external links by one holding the episodes, in the
    order of their ``episode_index`` (the order of the run, whatever the order they
    finished in), then remove the part files. On an error nothing changes."""
    with h5py.File(files.main, "r") as src:
        names = [f"episode_{k}" for k in range(total_episodes)]
        names.sort(key=lambda name: int(src[name].attrs.get("episode_index", -1)))
        with new_hdf5(files.main, size_hint + (1 << 20), "consolidating the dataset", libver=LIBVER) as dst:
            copy_episodes(src, [(name, k) for k, name in enumerate(names)], dst)
    shutil.rmtree(files.parts, ignore_errors=True)
