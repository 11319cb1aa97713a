"""Thread counts of numba and torch, settable from every command.

On 2 shared cores, 2 threads of either ran many times slower than 1 under contention,
while on a quiet machine numba's OpenMP layer with 2 threads was fastest: so counts are
options, checked here once, never guessed inside the library.
"""

from __future__ import annotations

from toolkit.errors import AutosearchError


def set_numba_threads(count: int) -> None:
    """Use ``count`` numba threads (1 .. the number numba started with)."""
    import numba

    limit = numba.config.NUMBA_NUM_THREADS
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= limit:
        raise AutosearchError(f"numba threads must be an integer in 1..{limit} (this machine's cores), got {count!r}")
    numba.set_num_threads(count)


def set_torch_threads(count: int) -> None:
    """Use ``count`` torch intra-op threads (1 .. the number of cores)."""
    import os

    import torch

    limit = os.cpu_count() or 1
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= limit:
        raise AutosearchError(f"torch threads must be an integer in 1..{limit} (this machine's cores), got {count!r}")
    torch.set_num_threads(count)


def set_threads(numba_threads: int | None = None, torch_threads: int | None = None) -> None:
    """Set whichever counts are given (None leaves a library's setting)."""
    if numba_threads is not None:
        set_numba_threads(numba_threads)
    if torch_threads is not None:
        set_torch_threads(torch_threads)
