"""Refusing work that cannot fit in memory, before it starts.

A count from a user (worlds, episodes, steps) multiplies into arrays; a typo such as
``--count 1000000000000`` must be one line saying so, not a ``MemoryError`` after
minutes, or a machine swapping to a halt.
"""

from __future__ import annotations

import os

from toolkit.errors import AutosearchError

#: Share of the machine's physical memory one command may plan to hold.
SHARE = 0.5


def physical_memory() -> int | None:
    """Bytes of physical memory, or None where the system does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _size(n: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n / 2**10:,.1f} KiB"


def check_fits(nbytes: float, what: str, fix: str) -> None:
    """Refuse when ``what`` needs more than ``SHARE`` of physical memory (``nbytes``)."""
    total = physical_memory()
    if total is not None and nbytes > SHARE * total:
        raise AutosearchError(f"{what} would need about {_size(nbytes)} of memory, more than this machine can give "
                              f"(it has {_size(total)}): {fix}")
