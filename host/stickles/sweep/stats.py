"""Summaries over a cell's seeds: the mean with a Student t interval, and when
the mean best score first passed half its final value."""

import math
from collections.abc import Sequence

import numpy as np


def _t_central(t: float, df: int) -> float:
    """P(|T| < t) for Student's t with integer df (Abramowitz and Stegun
    26.7.3 and 26.7.4: finite sums in theta = atan(t / sqrt(df)))."""
    theta = math.atan(t / math.sqrt(df))
    c2 = math.cos(theta) ** 2
    if df % 2 == 0:
        term = total = 1.0
        for j in range(1, df // 2):
            term *= (2 * j - 1) / (2 * j) * c2
            total += term
        return math.sin(theta) * total
    if df == 1:
        return 2 * theta / math.pi
    term = total = math.cos(theta)
    for j in range(1, (df - 1) // 2):
        term *= 2 * j / (2 * j + 1) * c2
        total += term
    return 2 / math.pi * (theta + math.sin(theta) * total)


def t_quantile(level: float, df: int) -> float:
    """The t with P(|T| < t) = level (0.95: the two-sided 95% critical
    value, 12.706 for df 1, 2.262 for df 9), by bisection."""
    lo, hi = 0.0, 1.0
    while _t_central(hi, df) < level:
        lo, hi = hi, 2 * hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _t_central(mid, df) < level else (lo, mid)
    return 0.5 * (lo + hi)


def mean_interval(
    values: Sequence[float], level: float = 0.95
) -> tuple[float, float | None, float | None]:
    """(mean, low, high): the Student t interval of the mean over seeds,
    mean -/+ t(level, n - 1) * sd / sqrt(n); no interval (None) for one value."""
    v = np.asarray(values, dtype=np.float64)
    mean = float(v.mean())
    if v.size < 2:
        return mean, None, None
    half = t_quantile(level, v.size - 1) * float(v.std(ddof=1)) / math.sqrt(v.size)
    return mean, mean - half, mean + half


def half_generation(mean_best: Sequence[float]) -> int | None:
    """The first generation whose mean best reached half the last one's
    (None when the last mean best is not positive)."""
    m = np.asarray(mean_best, dtype=np.float64)
    if m.size == 0 or not m[-1] > 0:
        return None
    return int(np.argmax(m >= 0.5 * m[-1]))
