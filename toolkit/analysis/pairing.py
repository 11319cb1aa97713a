"""Episodes of two runs paired: episode k of one run is episode k of the other when both
ran the same world, episode id and seed from the same start pose (two methods under one
evaluation config), so a ratio between them can resample the pairs together
(``bootstrap.ratio_interval(paired=True)``) and the start-to-start variation leaves
its interval.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from toolkit.analysis.metrics import EpisodeMetrics


@dataclasses.dataclass(frozen=True)
class Pairing:
    """Positions ``a[k]`` and ``b[k]`` (int64 (n,)) of the same episode in two runs,
    sorted by world and episode id; empty with the ``reason`` where the runs do not
    hold the same episodes. True when paired."""

    a: np.ndarray
    b: np.ndarray
    reason: str = ""

    def __bool__(self) -> bool:
        return not self.reason


def _unpaired(reason: str) -> Pairing:
    empty = np.zeros(0, np.int64)
    return Pairing(empty, empty, reason)


def pair_episodes(a: EpisodeMetrics, b: EpisodeMetrics) -> Pairing:
    """Pair every episode of ``a`` with the one of ``b`` of the same world and episode
    id, where the two hold the same episodes: the same (world, episode) ids, seeds
    and recorded start poses."""
    if len(a) == 0 or len(a) != len(b):
        return _unpaired("they evaluated different worlds or episodes")
    ia = np.lexsort((a.episode, a.world))
    ib = np.lexsort((b.episode, b.world))
    if not (np.array_equal(a.world[ia], b.world[ib]) and np.array_equal(a.episode[ia], b.episode[ib])):
        return _unpaired("they evaluated different worlds or episodes")
    if not np.array_equal(a.seed[ia], b.seed[ib]):
        return _unpaired("they used different seeds, so their starts and draws differ")
    sa, sb = a.start[ia], b.start[ib]
    if not (np.isfinite(sa).all() and np.isfinite(sb).all()):
        return _unpaired("their start poses were not recorded")
    if not np.allclose(sa, sb):
        return _unpaired("their start poses differ")
    return Pairing(ia, ib)
