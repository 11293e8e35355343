"""The statistical tests a claim can name (scipy.stats), each giving the
one-sided p-value for the claim, the one-sided p-value against it, and an
effect size with its name. docs/claims.md states what each one tests.

    welch          Welch's t-test of mean(a) vs mean(b); effect: Cohen's d
                   (pooled standard deviation)
    mann-whitney   Mann-Whitney U of a vs b; effect: the rank-biserial
                   correlation 2 U_a / (n_a n_b) - 1
    tost           two one-sided Welch tests that |mean(a) - mean(b)| < margin
                   (on ln values for a ratio margin); against: that the
                   difference lies beyond the margin (the smaller one-sided
                   p, doubled); effect: Cohen's d, or the ratio of geometric
                   means for a ratio margin
    paired-t       one-sample t-test of the per-run difference statistic -
                   baseline; effect: d_z = mean / sd of the differences
    wilcoxon       Wilcoxon signed-rank test of those differences; effect:
                   the matched-pairs rank-biserial correlation
    binomial       exact binomial test of the share of runs that meet a
                   threshold against a claimed share; effect: the share
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..errors import StickleError

# what a test compares: groups a and b; each run's statistic with its
# baseline; the share of runs that meet a threshold with a claimed share
TWO_GROUP, PAIRED, SHARE = "two groups", "paired", "share"
OPPOSITE = {"greater": "less", "less": "greater"}


@dataclass(frozen=True)
class Outcome:
    """p_for: the one-sided p-value of the claim; p_against: of its opposite;
    effect: the effect size, named by effect_name."""

    p_for: float
    p_against: float
    effect: float
    effect_name: str


def cohen_d(a: np.ndarray, b: np.ndarray) -> float:
    """(mean a - mean b) over the pooled standard deviation."""
    na, nb = len(a), len(b)
    pooled = ((na - 1) * a.var(ddof=1) + (nb - 1) * b.var(ddof=1)) / (na + nb - 2)
    diff = float(a.mean() - b.mean())
    return diff / math.sqrt(pooled) if pooled > 0 else math.copysign(math.inf, diff)


def _welch(a, b, alternative: str) -> float:
    return float(stats.ttest_ind(a, b, equal_var=False, alternative=alternative).pvalue)


def welch(a: np.ndarray, b: np.ndarray, direction: str) -> Outcome:
    return Outcome(
        _welch(a, b, direction),
        _welch(a, b, OPPOSITE[direction]),
        cohen_d(a, b),
        "d",
    )


def mann_whitney(a: np.ndarray, b: np.ndarray, direction: str) -> Outcome:
    def p(alt):
        return float(stats.mannwhitneyu(a, b, alternative=alt).pvalue)

    u = float(stats.mannwhitneyu(a, b, alternative="two-sided").statistic)
    return Outcome(
        p(direction), p(OPPOSITE[direction]), 2 * u / (len(a) * len(b)) - 1, "r_rb"
    )


def tost(
    a: np.ndarray, b: np.ndarray, margin: float | None, ratio: float | None
) -> Outcome:
    """Equivalence within +-margin, or within a factor `ratio` (> 1) of the
    geometric means (tested on ln values with margin ln ratio)."""
    if ratio is not None:
        x, y, m = np.log(a), np.log(b), math.log(ratio)
        effect, name = math.exp(float(x.mean() - y.mean())), "ratio"
    elif margin is not None:
        x, y, m = a, b, float(margin)
        effect, name = cohen_d(a, b), "d"
    else:
        raise ValueError("tost needs a margin or a ratio (stickles.claims.parse)")
    above_low = _welch(x + m, y, "greater")  # H0: diff <= -m
    below_high = _welch(x - m, y, "less")  # H0: diff >= +m
    beyond = min(_welch(x - m, y, "greater"), _welch(x + m, y, "less"))
    return Outcome(max(above_low, below_high), min(1.0, 2 * beyond), effect, name)


def paired_t(diff: np.ndarray, direction: str) -> Outcome:
    def p(alt):
        return float(stats.ttest_1samp(diff, 0.0, alternative=alt).pvalue)

    sd = float(diff.std(ddof=1))
    mean = float(diff.mean())
    effect = mean / sd if sd > 0 else math.copysign(math.inf, mean)
    return Outcome(p(direction), p(OPPOSITE[direction]), effect, "d_z")


def wilcoxon(diff: np.ndarray, direction: str) -> Outcome:
    def p(alt):
        return float(stats.wilcoxon(diff, alternative=alt).pvalue)

    nonzero = diff[diff != 0]
    ranks = stats.rankdata(np.abs(nonzero))
    plus, minus = ranks[nonzero > 0].sum(), ranks[nonzero < 0].sum()
    effect = float((plus - minus) / (plus + minus)) if len(nonzero) else 0.0
    return Outcome(p(direction), p(OPPOSITE[direction]), effect, "r_rb")


def binomial(hits: int, n: int, share: float, direction: str) -> Outcome:
    def p(alt):
        return float(stats.binomtest(hits, n, share, alternative=alt).pvalue)

    return Outcome(p(direction), p(OPPOSITE[direction]), hits / n, "share")


@dataclass(frozen=True)
class ClaimTest:
    """A test a claim names: what it compares (TWO_GROUP, PAIRED or SHARE)
    and its function, taking (a, b, direction), or (a, b, margin, ratio) for
    tost; (differences, direction); (hits, n, share, direction)."""

    compares: str
    run: Callable[..., Outcome]


TESTS = {
    "welch": ClaimTest(TWO_GROUP, welch),
    "mann-whitney": ClaimTest(TWO_GROUP, mann_whitney),
    "tost": ClaimTest(TWO_GROUP, tost),
    "paired-t": ClaimTest(PAIRED, paired_t),
    "wilcoxon": ClaimTest(PAIRED, wilcoxon),
    "binomial": ClaimTest(SHARE, binomial),
}


def two_sided(o: Outcome) -> float:
    """The two-sided p-value of a test's outcome: twice its smaller
    one-sided p-value, at most 1."""
    return min(1.0, 2 * min(o.p_for, o.p_against))


def claim_test(name, where: str) -> ClaimTest:
    """The test called `name`; another name is one error at `where` naming
    the known tests."""
    if not isinstance(name, str) or name not in TESTS:
        raise StickleError(
            f"{where}: unknown test {name!r} (known: {', '.join(TESTS)})"
        )
    return TESTS[name]


def share_interval(hits: int, n: int) -> tuple[float, float]:
    """The exact (Clopper-Pearson) 95% interval of a share of runs."""
    ci = stats.binomtest(hits, n).proportion_ci(0.95)
    return float(ci.low), float(ci.high)
