"""autosearch: worlds, a batched search simulator, frontier baselines and deep RL."""

import hashlib
import os
from pathlib import Path


def source_digest() -> str:
    """Short SHA-256 of every source file of the package."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _use_source_keyed_numba_cache() -> None:
    """Numba's on-disk cache keys a function on its own file only: a kernel cached
    before a change to a function it calls in another module keeps the old code. So
    the cache lives in a folder named by a digest of all sources (unless the user
    chose one with NUMBA_CACHE_DIR)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(base / "autosearch" / "numba" / source_digest())


_use_source_keyed_numba_cache()
