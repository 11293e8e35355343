"""A claims file's verdicts on a sweep's per-run statistics (docs/claims.md):
each claim tested per block (a combination of its `each` axes), the blocks
combined (the claim must hold in every one), the p-values Holm-adjusted over
the file, and one verdict per claim; and a family of two-sided claims that
two groups differ (`differences`, which `stickles compare-strategies` makes)."""

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ..labels import cell_label
from ..measures.runstats import RunStats
from ..stats import Interval, holm, interval
from ..sweep.spec import SweepSpec
from ..tomlio import dotted_get
from . import inference
from .parse import Claim, ClaimsFile, Selector


@dataclass(frozen=True)
class Group(Interval):
    """A group's runs summarised: n, mean and 95% interval (None below two
    runs) of its values; for a binomial claim, the share of runs counted."""

    label: str


@dataclass(frozen=True)
class BlockResult:
    """One test of a claim (one combination of its `each` axes)."""

    block: dict[str, Any]
    groups: tuple[Group, ...]
    outcome: inference.Outcome | None
    note: str = ""


@dataclass(frozen=True)
class ClaimResult:
    """A claim's verdict. p_for / p_against combine the blocks (the largest
    p_for: the claim holds in every block; the smallest p_against times the
    number of blocks); the _holm values are adjusted over the file's claims.
    decisive: the block whose p_for is the claim's (or None)."""

    claim: Claim
    blocks: tuple[BlockResult, ...]
    p_for: float
    p_against: float
    p_holm: float
    p_against_holm: float
    verdict: str
    note: str
    decisive: int | None


T = TypeVar("T")


def _given(value: T | None, key: str, claim: Claim) -> T:
    """A key the claim's test requires (stickles.claims.parse refuses a claim
    without it)."""
    if value is None:
        raise ValueError(f"claim {claim.name!r} has no {key}")
    return value


def _base_value(spec: SweepSpec, key: str) -> Any:
    return dotted_get(spec.base, key)


def _matches(selector: Selector, cell: dict[str, Any], spec: SweepSpec) -> bool:
    for key, values in selector.items():
        value = cell[key] if key in cell else _base_value(spec, key)
        if value not in values:
            return False
    return True


def _absent(claim: Claim, spec: SweepSpec) -> str | None:
    """Why the claim's groups select no cell of the sweep's grid, or None."""
    cells = spec.cells()
    for label in ("where", "a", "b"):
        selector = {**claim.where, **getattr(claim, label)}
        if not any(_matches(selector, c, spec) for c in cells):
            wanted = ", ".join(
                f"{k}={'|'.join(map(str, v))}" for k, v in selector.items()
            )
            group = "" if label == "where" else f" (group {label})"
            return f"no cell has {wanted}{group}"
    return None


def _blocks(claim: Claim, spec: SweepSpec) -> list[dict[str, Any]]:
    axes = dict(spec.axes)
    lists = [axes.get(k, (_base_value(spec, k),)) for k in claim.each]
    return [
        dict(zip(claim.each, combo, strict=True)) for combo in itertools.product(*lists)
    ]


def _values(runs: list[RunStats], stat: str) -> np.ndarray:
    v = np.array([r.values[stat] for r in runs], dtype=np.float64)
    return v[~np.isnan(v)]


def _group(label: str, values: np.ndarray) -> Group:
    i = interval(values)
    return Group(i.n, i.mean, i.low, i.high, label)


def _selector(claim: Claim, block: dict[str, Any], extra: Selector) -> Selector:
    return {**claim.where, **extra, **{k: (v,) for k, v in block.items()}}


def _select(runs, claim, block, extra, spec) -> list[RunStats]:
    sel = _selector(claim, block, extra)
    return [r for r in runs if _matches(sel, r.cell, spec)]


def claim_cells(claim: Claim, spec: SweepSpec) -> list[int]:
    """The indices in `spec.cells()` of the grid cells whose runs the claim's
    tests read (its groups' in every block; none for a claim whose groups
    select no cell, which is "not in this sweep")."""
    if _absent(claim, spec) is not None:
        return []
    two = inference.TESTS[claim.test].compares == inference.TWO_GROUP
    selectors = [
        _selector(claim, block, group)
        for block in _blocks(claim, spec)
        for group in ((claim.a, claim.b) if two else ({},))
    ]
    return [
        i
        for i, cell in enumerate(spec.cells())
        if any(_matches(s, cell, spec) for s in selectors)
    ]


def _evaluate_block(claim: Claim, block, runs, spec) -> BlockResult:
    test = inference.TESTS[claim.test]
    if test.compares == inference.TWO_GROUP:
        a = _values(_select(runs, claim, block, claim.a, spec), claim.statistic)
        b = _values(_select(runs, claim, block, claim.b, spec), claim.statistic)
        groups = (_group("a", a), _group("b", b))
        if min(len(a), len(b)) < 2:
            return BlockResult(block, groups, None, "fewer than 2 runs in a group")
        if claim.test != "tost":
            return BlockResult(block, groups, test.run(a, b, claim.direction))
        if claim.ratio_margin is not None and (a.min() <= 0 or b.min() <= 0):
            return BlockResult(
                block, groups, None, "a ratio margin needs positive values"
            )
        out = test.run(a, b, claim.margin, claim.ratio_margin)
        return BlockResult(block, groups, out)
    chosen = _select(runs, claim, block, {}, spec)
    if test.compares == inference.PAIRED:
        baseline = _given(claim.baseline, "baseline", claim)
        pairs = np.array(
            [(r.values[claim.statistic], r.values[baseline]) for r in chosen],
            dtype=np.float64,
        ).reshape(-1, 2)
        pairs = pairs[~np.isnan(pairs).any(axis=1)]
        groups = (
            _group(claim.statistic, pairs[:, 0]),
            _group(baseline, pairs[:, 1]),
        )
        diff = pairs[:, 0] - pairs[:, 1]
        if len(diff) < 2 or (claim.test == "wilcoxon" and not diff.any()):
            return BlockResult(block, groups, None, "fewer than 2 paired runs")
        return BlockResult(block, groups, test.run(diff, claim.direction))
    values = _values(chosen, claim.statistic)
    hits = int(
        np.sum(values >= claim.at_least)
        if claim.at_least is not None
        else np.sum(values <= claim.at_most)
    )
    if len(values) == 0:
        return BlockResult(
            block, (Group(0, math.nan, None, None, "runs"),), None, "no runs"
        )
    share = _given(claim.share, "share", claim)
    low, high = inference.share_interval(hits, len(values))
    groups = (
        Group(len(values), hits / len(values), low, high, "runs counted"),
        Group(0, share, None, None, "claimed share"),
    )
    out = test.run(hits, len(values), share, claim.direction)
    return BlockResult(block, groups, out)


def evaluate_claims(
    claims: ClaimsFile, spec: SweepSpec, runs: list[RunStats]
) -> list[ClaimResult]:
    """Every claim's verdict on a sweep's finished runs (see the claims page).

    Args:
        claims: What `load_claims` returns.
        spec: The sweep's grid.
        runs: The finished runs' statistics (one RunStats each).
    """
    partial: list[
        tuple[Claim, tuple[BlockResult, ...], float, float, str, int | None]
    ] = []
    for claim in claims.claims:
        absent = _absent(claim, spec)
        if absent is not None:
            partial.append((claim, (), math.nan, math.nan, absent, None))
            continue
        blocks = tuple(
            _evaluate_block(claim, b, runs, spec) for b in _blocks(claim, spec)
        )
        missing = [b for b in blocks if b.outcome is None]
        if missing:
            label = cell_label(missing[0].block)
            partial.append(
                (claim, blocks, math.nan, math.nan, f"{label}: {missing[0].note}", None)
            )
            continue
        outcomes = [b.outcome for b in blocks if b.outcome is not None]
        fors = [o.p_for for o in outcomes]
        best = int(np.argmax(fors))
        p_against = min(1.0, len(blocks) * min(o.p_against for o in outcomes))
        partial.append((claim, blocks, fors[best], p_against, "", best))
    p_holm = holm([p[2] for p in partial])
    against_holm = holm([p[3] for p in partial])
    out = []
    for (claim, blocks, p_for, p_against, note, decisive), ph, pa in zip(
        partial, p_holm, against_holm, strict=True
    ):
        if note and not blocks:
            verdict = "not in this sweep"
        elif ph < claims.alpha:
            verdict = "reproduced"
        elif pa < claims.alpha:
            verdict = "refuted"
        else:
            verdict = "inconclusive"
        out.append(
            ClaimResult(
                claim, blocks, p_for, p_against, ph, pa, verdict, note, decisive
            )
        )
    return out


@dataclass(frozen=True)
class Difference:
    """A two-sided claim that group a's mean differs from group b's, by
    Welch's t-test: its p-value, and the Holm-adjusted one over its family."""

    p: float
    p_holm: float


def differences(
    family: Sequence[tuple[Sequence[float], Sequence[float]]],
) -> list[Difference]:
    """A family of two-sided claims, one per pair of groups (a, b) of two or
    more values each, evaluated together: Welch's two-sided p-values,
    Holm-adjusted over the family."""
    ps = [
        inference.two_sided(
            inference.welch(
                np.asarray(a, dtype=np.float64),
                np.asarray(b, dtype=np.float64),
                "greater",
            )
        )
        for a, b in family
    ]
    return [Difference(p, q) for p, q in zip(ps, holm(ps), strict=True)]
