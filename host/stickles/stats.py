"""Summaries over a cell's seeds (scipy.stats): the mean with a Student t
interval (`Interval`, which the report's cell summaries, the claims' groups and
the strategy comparison extend), and Holm's step-down adjustment of a family
of p-values."""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Interval:
    """A mean over n values and its 95% t interval (low, high: None below two
    values; mean NaN for none)."""

    n: int
    mean: float
    low: float | None
    high: float | None


def interval(values: Sequence[float] | np.ndarray, level: float = 0.95) -> Interval:
    """The Student t interval of the mean over the values that are not NaN,
    mean -/+ t(level, n - 1) * sd / sqrt(n), with their number n; no interval
    (None) for fewer than two values, no mean (NaN) for none."""
    v = np.asarray(values, dtype=np.float64)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return Interval(0, float("nan"), None, None)
    mean = float(v.mean())
    if v.size < 2:
        return Interval(1, mean, None, None)
    t = float(stats.t.ppf(0.5 + level / 2, v.size - 1))
    half = t * float(v.std(ddof=1)) / math.sqrt(v.size)
    return Interval(int(v.size), mean, mean - half, mean + half)


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given: the i-th
    smallest of m is multiplied by m - i (i from 0), then made monotone and
    capped at 1. NaN entries are left out of the family and stay NaN."""
    a = np.asarray(p, dtype=np.float64)
    keep = np.flatnonzero(~np.isnan(a))
    order = keep[np.argsort(a[keep], kind="stable")]
    m = len(order)
    out = np.full(a.shape, np.nan)
    running = 0.0
    for i, j in enumerate(order):
        running = max(running, min(1.0, (m - i) * a[j]))
        out[j] = running
    return out.tolist()
