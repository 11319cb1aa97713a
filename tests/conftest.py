"""Shared test fixtures: the ../shared data folder beside the repository; one numba and
one torch thread by default (2 threads ran many times slower on a busy 2-core machine;
tests that need 2 ask for them)."""

from pathlib import Path

import numba
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"

numba.set_num_threads(1)


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip("../shared is not beside the repository")
    return SHARED
