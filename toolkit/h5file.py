"""Writing HDF5 files so that a full or failing disk is one clean error.

HDF5 writing straight to a disk that fills up fails badly: h5py raises from
deallocators, the library prints hundreds of lines of error stack, keeps the file open
with unwritten metadata, and the interpreter may crash on exit (measured on a full
tmpfs: exit 139 after about 500 lines). So a new file is built in memory (HDF5's core
driver without a backing store, which gives the bytes HDF5 would write to disk, byte
for byte) and then written with plain Python I/O under a temporary name (fsync,
rename: ``toolkit.rundir.atomic_path``), whose errors are ordinary ``OSError``s that
leave nothing behind. A file too large to build in memory is written in place, after
checking that the disk has room for it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from toolkit.errors import AutosearchError
from toolkit.memory import physical_memory
from toolkit.rundir import atomic_path

#: A file is built in memory when its expected size is at most this share of the
#: machine's memory.
MEMORY_SHARE = 0.25
#: Growth step of an in-memory file (bytes); it does not change the file's bytes.
_BLOCK = 1 << 20


def _in_memory(size_hint: int) -> bool:
    total = physical_memory()
    return total is None or size_hint <= MEMORY_SHARE * total


def check_free_space(folder: str | os.PathLike, nbytes: float, what: str) -> None:
    """Refuse when the file system of ``folder`` has less than ``nbytes`` (plus 5 % and
    16 MB) free."""
    free = shutil.disk_usage(folder).free
    need = nbytes * 1.05 + (16 << 20)
    if free < need:
        raise AutosearchError(f"{what} needs about {need / 1e6:,.0f} MB but {str(folder)!r} has {free / 1e6:,.0f} MB "
                              "free: free some space or write elsewhere")


@contextlib.contextmanager
def new_hdf5(path: str | os.PathLike, size_hint: int = 0, what: str = "the file", **kwargs: Any) -> Iterator[Any]:
    """Yield a new, empty ``h5py.File`` (opened with ``kwargs``, e.g. ``libver``) that
    replaces ``path`` atomically when the block ends without error; on an error
    nothing is written. ``size_hint``: the expected size in bytes."""
    import h5py

    path = Path(path)
    if not _in_memory(size_hint):
        check_free_space(path.parent, size_hint, what)
        with atomic_path(path) as tmp, h5py.File(tmp, "w", **kwargs) as fh:
            yield fh
        return
    fh = h5py.File(f"{path.name}.{uuid.uuid4().hex}", "w", driver="core", backing_store=False, block_size=_BLOCK,
                   **kwargs)
    try:
        yield fh
        fh.flush()
        image = fh.id.get_file_image()
    finally:
        fh.close()
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as out:
            out.write(image)
