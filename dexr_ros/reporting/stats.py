"""Intervals over seeds: the percentile bootstrap every table and claim reports."""
import numpy as np


def bootstrap_ci(values, n=10_000, level=0.95, seed=0):
    """(mean, low, high) of the mean of `values`, percentile bootstrap over them."""
    v = np.asarray([x for x in values if np.isfinite(x)], np.float64)
    if v.size == 0:
        return float('nan'), float('nan'), float('nan')
    if v.size == 1:
        return float(v[0]), float(v[0]), float(v[0])
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, (n, v.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(v.mean()), float(lo), float(hi)


def fmt_ci(ci, digits=1):
    m, lo, hi = ci
    if not np.isfinite(m):
        return '-'           # nothing recorded
    return f'{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]'
