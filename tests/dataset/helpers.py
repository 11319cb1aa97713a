"""Comparisons shared by the dataset tests."""

import hashlib
from pathlib import Path

import numpy as np

from toolkit.dataset.reader import RolloutReader


def assert_episode_equal(a, b, attrs=True, skip_attrs=("id", "total_steps")):
    """Every array of two episodes equal, dtype included (NaN equal to NaN)."""
    xa, xb = a.arrays(), b.arrays()
    assert sorted(xa) == sorted(xb)
    for key in xa:
        assert xa[key].dtype == xb[key].dtype, key
        assert xa[key].shape == xb[key].shape, key
        assert np.array_equal(xa[key], xb[key], equal_nan=xa[key].dtype.kind == "f"), key
    if attrs:
        ka = {k: v for k, v in a.attrs.items() if k not in skip_attrs}
        kb = {k: v for k, v in b.attrs.items() if k not in skip_attrs}
        assert ka.keys() == kb.keys()
        for k in ka:
            assert ka[k] == kb[k] or (ka[k] != ka[k] and kb[k] != kb[k]), k  # NaN alpha


def read_all(path):
    with RolloutReader(path) as r:
        return list(r.episodes())


def tree_digest(path) -> dict:
    """SHA-256 and mtime of every file under ``path``: proves a reader modified nothing."""
    out = {}
    for p in sorted(Path(path).rglob("*")):
        if p.is_file():
            out[str(p.relative_to(path))] = (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
    return out
