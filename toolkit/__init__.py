"""autosearch: worlds, a batched search simulator, frontier baselines and deep RL."""

import hashlib
import os
import sys
from pathlib import Path


def source_digest() -> str:
    """Short SHA-256 of every source file of the package that uses numba (compiled
    code only calls code in such files; editing the others keeps the cache)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" not in text:
            continue
        h.update(path.relative_to(root).as_posix().encode())
        h.update(text)
    return h.hexdigest()[:16]


#: Marks a NUMBA_CACHE_DIR set by this function, so a child process running other
#: sources does not take it for the user's choice.
_OURS = "AUTOSEARCH_NUMBA_CACHE_DIR"


def _use_source_keyed_numba_cache() -> None:
    """Numba's on-disk cache keys a function on its own file only: a kernel cached
    before a change to a function it calls in another module keeps the old code. So
    the cache lives in a folder named by a digest of all sources (unless the user
    chose one with NUMBA_CACHE_DIR)."""
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen and chosen != os.environ.get(_OURS):  # the user's choice (not inherited from us)
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = str(base / "autosearch" / "numba" / source_digest())
    if "numba" in sys.modules:  # already configured: set it directly
        sys.modules["numba"].config.CACHE_DIR = folder
    else:  # numba reads it when first imported (importing numba here would slow --help)
        os.environ["NUMBA_CACHE_DIR"] = os.environ[_OURS] = folder


_use_source_keyed_numba_cache()
