"""Bootstrap intervals against exact enumeration, a slow reference and fixed seeds."""

import itertools

import numpy as np
import pytest

from toolkit.analysis.bootstrap import RESAMPLES, mean_interval, ratio_interval, resample_indices


def exact_quantile(x, q):
    """The q-quantile of the exact bootstrap distribution of the mean of x: every one
    of the n^n resamples, equally likely."""
    means = sorted(np.mean([x[i] for i in idx]) for idx in itertools.product(range(len(x)), repeat=len(x)))
    return means[min(len(means) - 1, int(q * len(means)))]


def test_mean_interval_matches_exact_enumeration():
    x = [0.0, 1.0, 3.0, 7.0]  # 256 equally likely resamples
    lo, hi = mean_interval(x)
    # 10,000 resamples: the estimated 2.5 % point lies between the exact 2 % and 3 % points
    assert exact_quantile(x, 0.02) <= lo <= exact_quantile(x, 0.03)
    assert exact_quantile(x, 0.97) <= hi <= exact_quantile(x, 0.98)


def test_mean_interval_equals_slow_reference():
    x = np.array([2.0, 20.0, 1.5, 4.0, 0.5])
    rng = np.random.default_rng(0)  # the documented seed, one block of 10,000 x 5 draws
    idx = rng.integers(0, 5, size=(RESAMPLES, 5))
    stats = sorted(sum(x[i] for i in row) / 5 for row in idx)

    def quantile(q):  # numpy's default (linear) quantile, by hand
        pos = q * (len(stats) - 1)
        k = int(pos)
        return stats[k] + (pos - k) * (stats[k + 1] - stats[k])

    lo, hi = mean_interval(x)
    assert lo == pytest.approx(quantile(0.025), abs=1e-12) and hi == pytest.approx(quantile(0.975), abs=1e-12)
    assert mean_interval(x) == (lo, hi)  # seeded: the same every time


def test_degenerate_and_empty():
    assert mean_interval([3.0, 3.0, 3.0]) == (3.0, 3.0)
    assert all(np.isnan(mean_interval([])))


def test_strata_keep_their_episodes():
    strata = np.array(["a", "a", "b", "b", "b"])
    idx = resample_indices(5, 200, np.random.default_rng(0), strata)
    assert np.all(idx[:, :2] < 2) and np.all(idx[:, 2:] >= 2)  # column k stays in its stratum
    # a pooled mean of 0, 0 (world a) and 10, 10, 10 (world b) cannot move when worlds keep their counts
    assert mean_interval([0, 0, 10, 10, 10], strata=strata) == (6.0, 6.0)
    lo, hi = mean_interval([0, 0, 10, 10, 10])
    assert lo < 6.0 < hi


def test_paired_ratio():
    b = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    # a = 2 b episode for episode: every paired resample has ratio 2
    assert ratio_interval(2 * b, b, paired=True) == pytest.approx((2.0, 2.0))
    lo, hi = ratio_interval(2 * b, b, paired=False)
    assert lo < 2.0 < hi  # unpaired, the start-to-start variation stays in
    with pytest.raises(ValueError):
        ratio_interval(b, b[:3], paired=True)
    # a resample whose denominator is 0 counts as an infinite ratio, not a dropped one
    assert ratio_interval([1.0, 1.0], [0.0, 0.0]) == (np.inf, np.inf)
