"""Intervals over seeds: the percentile bootstrap every table and claim reports."""
import numpy as np


class Interval(tuple):
    """(mean, low, high), unpacked like a tuple, with n: how many values it came from."""

    def __new__(cls, mean, low, high, n):
        self = super().__new__(cls, (mean, low, high))
        self.n = n
        return self

    def __getnewargs__(self):          # copy and pickle rebuild it through __new__
        return (*self, self.n)


def one_value(*cis):
    """True where any of these intervals is of a single value: [x, x] there is no interval at
    all, and no verdict may read it as certain (a cell whose other seeds have not run yet)."""
    return any(getattr(ci, 'n', None) == 1 for ci in cis)


ONE_SEED = 'one seed only, no interval'


def bootstrap_ci(values, n=10_000, level=0.95, seed=0):
    """(mean, low, high) of the mean of `values`, percentile bootstrap over them (an Interval:
    its n is how many values)."""
    v = np.asarray([x for x in values if np.isfinite(x)], np.float64)
    if v.size == 0:
        return Interval(float('nan'), float('nan'), float('nan'), 0)
    if v.size == 1:
        return Interval(float(v[0]), float(v[0]), float(v[0]), 1)
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, (n, v.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return Interval(float(v.mean()), float(lo), float(hi), v.size)


def fmt_ci(ci, digits=1):
    m, lo, hi = ci
    if not np.isfinite(m):
        return '-'           # nothing recorded
    return f'{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]'
