"""Thread settings checked once, with one-line errors."""

import numba
import pytest
import torch

from toolkit.errors import AutosearchError
from toolkit.threads import set_threads


def test_thread_counts_are_checked():
    before_numba, before_torch = numba.get_num_threads(), torch.get_num_threads()
    try:
        set_threads(1, 1)
        assert numba.get_num_threads() == 1 and torch.get_num_threads() == 1
        set_threads(None, None)  # leaves both
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(before_numba)
        torch.set_num_threads(before_torch)
    for bad in (0, -1, 10_000, 2.5, True):
        with pytest.raises(AutosearchError, match="numba threads must be an integer in 1.."):
            set_threads(numba_threads=bad)
        with pytest.raises(AutosearchError, match="torch threads must be an integer in 1.."):
            set_threads(torch_threads=bad)
