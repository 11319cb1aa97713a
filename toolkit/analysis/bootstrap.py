"""Percentile bootstrap intervals of means and of ratios of means, seeded.

Every interval in a table or figure of the toolkit comes from here: ``RESAMPLES``
resamples of the episodes (with replacement, the same size), drawn from
``numpy.random.default_rng(SEED)``, and the 2.5 % and 97.5 % quantiles of the
resampled statistic. The seed is fixed so that a report regenerated from the same run
folders has the same intervals.

``strata`` keeps the number of episodes of each group (e.g. each world of a pooled
world type) fixed in every resample, so that pooling worlds never reweights them.
``paired`` ratios resample episode indices once for both samples: episode j of two
methods run with the same seed and ``--random-start`` shares the world and start pose,
so pairing removes the start-to-start variation from the ratio's interval.
"""

from __future__ import annotations

import numpy as np

#: Resamples per interval: the Monte Carlo error of a 95 % quantile is then about
#: 0.2 % of the interval's width, well below the digits the tables print.
RESAMPLES = 10_000
#: Seed of every interval (reports are reproducible).
SEED = 0
#: Coverage of the intervals.
LEVEL = 0.95
# Resample indices are drawn in blocks of at most this many entries (memory bound).
_BLOCK = 4_000_000


def _strata(n: int, strata: np.ndarray | None) -> list[np.ndarray]:
    """Positions of each stratum (one stratum of everything when ``strata`` is None)."""
    if strata is None:
        return [np.arange(n)]
    strata = np.asarray(strata)
    if strata.shape != (n,):
        raise ValueError(f"strata has shape {strata.shape}, expected ({n},)")
    return [np.flatnonzero(strata == s) for s in dict.fromkeys(strata.tolist())]


def resample_indices(n: int, count: int, rng: np.random.Generator, strata: np.ndarray | None = None) -> np.ndarray:
    """int64 (count, n): ``count`` resamples of positions 0..n-1, with replacement
    within each stratum (column k stays in the stratum of position k)."""
    out = np.empty((count, n), np.int64)
    for pos in _strata(n, strata):
        out[:, pos] = pos[rng.integers(0, len(pos), size=(count, len(pos)))]
    return out


def _blocks(n: int, resamples: int):
    step = max(1, _BLOCK // max(n, 1))
    for start in range(0, resamples, step):
        yield min(step, resamples - start)


def _interval(stats: np.ndarray, level: float) -> tuple[float, float]:
    # Infinite ratios (zero denominators) stand in as the largest float, so that linear
    # interpolation next to them stays defined; a quantile among them is infinite.
    big = np.finfo(np.float64).max
    q = np.quantile(np.where(np.isposinf(stats), big, stats), [(1 - level) / 2, (1 + level) / 2])
    lo, hi = (float("inf") if v > big / 2 else float(v) for v in q)
    return lo, hi


def mean_interval(x, strata=None, resamples: int = RESAMPLES, seed: int = SEED,
                  level: float = LEVEL) -> tuple[float, float]:
    """Bootstrap interval of the mean of ``x`` (float (n,)); (nan, nan) when empty."""
    x = np.asarray(x, np.float64)
    if x.size == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    stats = np.concatenate([x[resample_indices(x.size, k, rng, strata)].mean(axis=1)
                            for k in _blocks(x.size, resamples)])
    return _interval(stats, level)


def ratio_interval(a, b, paired: bool = False, strata_a=None, strata_b=None, resamples: int = RESAMPLES,
                   seed: int = SEED, level: float = LEVEL) -> tuple[float, float]:
    """Bootstrap interval of mean(a) / mean(b).

    Args:
        a, b: float (n_a,), (n_b,) per-episode values of two methods.
        paired: a[k] and b[k] are the same episode (world, start): resample them
            together (needs n_a == n_b; ``strata_a`` then serves both).
        strata_a, strata_b: group labels (n_a,), (n_b,) kept fixed in every resample.
    """
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.size == 0 or b.size == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    parts = []
    if paired:
        if a.size != b.size:
            raise ValueError(f"paired samples need the same size, got {a.size} and {b.size}")
        for k in _blocks(a.size, resamples):
            idx = resample_indices(a.size, k, rng, strata_a)
            parts.append(_ratio(a[idx].mean(axis=1), b[idx].mean(axis=1)))
    else:
        for k in _blocks(max(a.size, b.size), resamples):
            ia = resample_indices(a.size, k, rng, strata_a)
            ib = resample_indices(b.size, k, rng, strata_b)
            parts.append(_ratio(a[ia].mean(axis=1), b[ib].mean(axis=1)))
    return _interval(np.concatenate(parts), level)


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    # A resample whose denominator is 0 has no finite ratio: +inf keeps it in the
    # upper tail instead of silently dropping it.
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)
