"""Claims as data: a file of findings, each a comparison over a sweep's grid
cells, loaded, validated and evaluated on a sweep's per-run statistics.
docs/claims.md describes the file and the verdicts.

    alpha = 0.05                          # family-wise, Holm over the claims
    [[claim]]
    name = "ns2-ends-better"
    text = "NS 2 ends better than NS 15"  # shown in the report
    statistic = "last_best"               # a per-run statistic (RUN_STATS)
    test = "welch"                        # see stickles.sweep.inference
    direction = "greater"                 # a > b
    a = { "controller.ns" = 2 }           # a group: axis = value or [values]
    b = { "controller.ns" = 15 }
    where = { world = "rotating" }        # a filter on every group
    each = ["world", "body"]              # one test per combination; the
                                          # claim holds where it holds in each

Every error is one line naming the file, the claim and the key.
"""

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Experiment, with_overrides
from ..errors import StickleError
from ..resources import resolve_named
from ..tomlio import read_toml
from . import inference
from .runstats import RUN_STATS, RunStats
from .spec import SweepSpec, cell_label
from .stats import holm, mean_interval

TOP_KEYS = ("alpha", "claim")
CLAIM_KEYS = (
    "name",
    "text",
    "statistic",
    "test",
    "direction",
    "baseline",
    "a",
    "b",
    "where",
    "each",
    "margin",
    "ratio_margin",
    "at_least",
    "at_most",
    "share",
)
_MISSING = object()
NAME_KEYS = ("body", "world")  # values that name files: matched, not resolved
VERDICTS = ("reproduced", "refuted", "inconclusive", "not in this sweep")

Selector = dict[str, tuple[Any, ...]]


@dataclass(frozen=True)
class Claim:
    """One validated claim (see the module docstring)."""

    name: str
    text: str
    statistic: str
    test: str
    direction: str | None = None
    baseline: str | None = None
    a: Selector = field(default_factory=dict)
    b: Selector = field(default_factory=dict)
    where: Selector = field(default_factory=dict)
    each: tuple[str, ...] = ()
    margin: float | None = None
    ratio_margin: float | None = None
    at_least: float | None = None
    at_most: float | None = None
    share: float | None = None


@dataclass(frozen=True)
class ClaimsFile:
    path: Path
    alpha: float
    claims: tuple[Claim, ...]


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_value(key: str, value: Any, where: str) -> None:
    """A value a cell could have for `key`; one line if not."""
    if key in NAME_KEYS:
        if not isinstance(value, str) or not value:
            raise StickleError(
                f"{where}: unknown cell value {value!r} (a {key} name or file)"
            )
        return
    try:
        with_overrides(Experiment(), {key: value}, "value")
    except StickleError as e:
        problem = str(e).removeprefix("value: ")
        raise StickleError(
            f"{where}: unknown cell value {value!r}: {problem}"
        ) from None


def _check_key(key: str, where: str) -> None:
    """An experiment key that is a value (not a table such as `ga`)."""
    obj: Any = Experiment()
    for part in key.split("."):
        obj = getattr(obj, part, _MISSING)
    if obj is _MISSING or dataclasses.is_dataclass(obj):
        raise StickleError(
            f"{where}: unknown key {key!r} (an experiment key such "
            "as controller.ns, world, body)"
        )


def _selector(value: Any, where: str) -> Selector:
    if not isinstance(value, dict):
        raise StickleError(
            f"{where}: must be a table of axis = value(s), got {value!r}"
        )
    out = {}
    for key, values in _flatten(value):
        _check_key(key, where)
        values = values if isinstance(values, list) else [values]
        if not values:
            raise StickleError(f"{where}: {key!r}: empty group (no value listed)")
        for v in values:
            _check_value(key, v, f"{where}: {key!r}")
        out[key] = tuple(values)
    return out


def _flatten(table: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Dotted keys written without quotes are sub-tables in TOML."""
    out = []
    for key, value in table.items():
        if isinstance(value, dict):
            out.extend(_flatten(value, f"{prefix}{key}."))
        else:
            out.append((prefix + key, value))
    return out


def _statistic(value: Any, where: str) -> str:
    if value not in RUN_STATS:
        raise StickleError(
            f"{where}: unknown statistic {value!r} (known: {', '.join(RUN_STATS)})"
        )
    return value


def _optional_number(table, key, where, check, problem) -> float | None:
    if key not in table:
        return None
    value = table[key]
    if not _number(value) or not check(value):
        raise StickleError(f"{where}: key {key!r} {problem}, got {value!r}")
    return float(value)


def parse_claim(table: Any, where: str) -> Claim:
    """One [[claim]] table, validated."""
    if not isinstance(table, dict):
        raise StickleError(f"{where}: each [[claim]] must be a table")
    name = table.get("name")
    if not isinstance(name, str) or not name:
        raise StickleError(f"{where}: key 'name' missing or not a string")
    where = f"{where}: claim {name!r}"
    unknown = sorted(set(table) - set(CLAIM_KEYS))
    if unknown:
        raise StickleError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(CLAIM_KEYS)})"
        )
    for key in ("statistic", "test"):
        if key not in table:
            raise StickleError(f"{where}: key {key!r} missing")
    test = table["test"]
    if test not in inference.TESTS:
        raise StickleError(
            f"{where}: key 'test': unknown test {test!r} "
            f"(known: {', '.join(inference.TESTS)})"
        )
    statistic = _statistic(table["statistic"], f"{where}: key 'statistic'")
    text = table.get("text", name)
    if not isinstance(text, str):
        raise StickleError(f"{where}: key 'text' must be a string")
    groups = {
        k: _selector(table[k], f"{where}: key {k!r}")
        for k in ("a", "b", "where")
        if k in table
    }
    each = table.get("each", [])
    if not isinstance(each, list) or not all(isinstance(k, str) for k in each):
        raise StickleError(f"{where}: key 'each' must be a list of axis names")
    for k in each:
        _check_key(k, f"{where}: key 'each'")
    direction = table.get("direction")
    if test == "tost":
        if direction is not None:
            raise StickleError(
                f"{where}: key 'direction': an equivalence test has none"
            )
    elif direction not in ("greater", "less"):
        raise StickleError(
            f"{where}: key 'direction' must be 'greater' or 'less', got {direction!r}"
        )
    if test in inference.TWO_GROUP:
        for k in ("a", "b"):
            if k not in groups:
                raise StickleError(
                    f"{where}: key {k!r}: empty group (test "
                    f"{test!r} compares groups a and b)"
                )
        if groups["a"] == groups["b"]:
            raise StickleError(f"{where}: key 'b': the same group as 'a'")
    else:
        for k in ("a", "b"):
            if k in groups:
                raise StickleError(
                    f"{where}: key {k!r}: test {test!r} takes one "
                    "group, given by 'where'"
                )
    baseline = None
    if test in inference.PAIRED:
        if "baseline" not in table:
            raise StickleError(
                f"{where}: key 'baseline' missing (test {test!r} "
                "compares each run's statistic with its baseline)"
            )
        baseline = _statistic(table["baseline"], f"{where}: key 'baseline'")
        if baseline == statistic:
            raise StickleError(f"{where}: key 'baseline': the same as 'statistic'")
    elif "baseline" in table:
        raise StickleError(f"{where}: key 'baseline': only a paired test has one")
    margin = _optional_number(table, "margin", where, lambda v: v > 0, "must be > 0")
    ratio = _optional_number(
        table, "ratio_margin", where, lambda v: v > 1, "must be > 1"
    )
    if test == "tost" and (margin is None) == (ratio is None):
        raise StickleError(
            f"{where}: key 'margin': an equivalence test needs "
            "one of 'margin' and 'ratio_margin'"
        )
    if test != "tost" and (margin is not None or ratio is not None):
        raise StickleError(f"{where}: key 'margin': only test 'tost' has one")
    at_least = _optional_number(
        table, "at_least", where, math.isfinite, "must be a finite number"
    )
    at_most = _optional_number(
        table, "at_most", where, math.isfinite, "must be a finite number"
    )
    share = _optional_number(
        table, "share", where, lambda v: 0 < v < 1, "must be in (0, 1)"
    )
    if test == "binomial":
        if (at_least is None) == (at_most is None):
            raise StickleError(
                f"{where}: key 'at_least': a binomial test needs "
                "one of 'at_least' and 'at_most' (when a run counts)"
            )
        if share is None:
            raise StickleError(
                f"{where}: key 'share' missing (the claimed share of runs)"
            )
    elif at_least is not None or at_most is not None or share is not None:
        raise StickleError(
            f"{where}: key 'share': only test 'binomial' has "
            "at_least, at_most and share"
        )
    return Claim(
        name,
        text,
        statistic,
        test,
        direction,
        baseline,
        groups.get("a", {}),
        groups.get("b", {}),
        groups.get("where", {}),
        tuple(each),
        margin,
        ratio,
        at_least,
        at_most,
        share,
    )


def parse_claims(table: dict[str, Any], path: Path) -> ClaimsFile:
    where = str(path)
    unknown = sorted(set(table) - set(TOP_KEYS))
    if unknown:
        raise StickleError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(TOP_KEYS)})"
        )
    alpha = table.get("alpha", 0.05)
    if not _number(alpha) or not 0 < alpha < 1:
        raise StickleError(f"{where}: key 'alpha' must be in (0, 1), got {alpha!r}")
    raw = table.get("claim")
    if not isinstance(raw, list) or not raw:
        raise StickleError(f"{where}: key 'claim' missing: give [[claim]] tables")
    claims = tuple(parse_claim(c, where) for c in raw)
    names = [c.name for c in claims]
    for n in names:
        if names.count(n) > 1:
            raise StickleError(f"{where}: claim {n!r}: the name appears twice")
    return ClaimsFile(path, float(alpha), claims)


def load_claims(name_or_path: str | Path) -> ClaimsFile:
    """A claims file by path or shipped name (`paper`)."""
    path = resolve_named("claims", name_or_path)
    return parse_claims(read_toml(path), path)


# -- evaluation ---------------------------------------------------------------


@dataclass(frozen=True)
class Group:
    """A group's runs summarised: n, mean and 95% interval (None below two
    runs) of its values; for a binomial claim, the share of runs counted."""

    label: str
    n: int
    mean: float
    low: float | None
    high: float | None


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


def _base_value(spec: SweepSpec, key: str) -> Any:
    table: Any = spec.base
    for part in key.split("."):
        table = table.get(part) if isinstance(table, dict) else None
    return table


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
    mean, low, high = mean_interval(values)
    return Group(label, len(values), mean, low, high)


def _select(runs, claim, block, extra, spec) -> list[RunStats]:
    sel = {**claim.where, **extra, **{k: (v,) for k, v in block.items()}}
    return [r for r in runs if _matches(sel, r.cell, spec)]


def _evaluate_block(claim: Claim, block, runs, spec) -> BlockResult:
    if claim.test in inference.TWO_GROUP:
        a = _values(_select(runs, claim, block, claim.a, spec), claim.statistic)
        b = _values(_select(runs, claim, block, claim.b, spec), claim.statistic)
        groups = (_group("a", a), _group("b", b))
        if min(len(a), len(b)) < 2:
            return BlockResult(block, groups, None, "fewer than 2 runs in a group")
        if claim.test == "welch":
            return BlockResult(block, groups, inference.welch(a, b, claim.direction))
        if claim.test == "mann-whitney":
            out = inference.mann_whitney(a, b, claim.direction)
            return BlockResult(block, groups, out)
        if claim.ratio_margin is not None and (a.min() <= 0 or b.min() <= 0):
            return BlockResult(
                block, groups, None, "a ratio margin needs positive values"
            )
        out = inference.tost(a, b, claim.margin, claim.ratio_margin)
        return BlockResult(block, groups, out)
    chosen = _select(runs, claim, block, {}, spec)
    if claim.test in inference.PAIRED:
        pairs = np.array(
            [(r.values[claim.statistic], r.values[claim.baseline]) for r in chosen],
            dtype=np.float64,
        ).reshape(-1, 2)
        pairs = pairs[~np.isnan(pairs).any(axis=1)]
        groups = (
            _group(claim.statistic, pairs[:, 0]),
            _group(claim.baseline, pairs[:, 1]),
        )
        diff = pairs[:, 0] - pairs[:, 1]
        if len(diff) < 2 or (claim.test == "wilcoxon" and not diff.any()):
            return BlockResult(block, groups, None, "fewer than 2 paired runs")
        test = inference.paired_t if claim.test == "paired-t" else inference.wilcoxon
        return BlockResult(block, groups, test(diff, claim.direction))
    values = _values(chosen, claim.statistic)
    hits = int(
        np.sum(values >= claim.at_least)
        if claim.at_least is not None
        else np.sum(values <= claim.at_most)
    )
    if len(values) == 0:
        return BlockResult(
            block, (Group("runs", 0, math.nan, None, None),), None, "no runs"
        )
    low, high = inference.share_interval(hits, len(values))
    groups = (
        Group("runs counted", len(values), hits / len(values), low, high),
        Group("claimed share", 0, claim.share, None, None),
    )
    out = inference.binomial(hits, len(values), claim.share, claim.direction)
    return BlockResult(block, groups, out)


def evaluate_claims(
    claims: ClaimsFile, spec: SweepSpec, runs: list[RunStats]
) -> list[ClaimResult]:
    """Every claim's verdict on a sweep's finished runs (see docs/claims.md)."""
    partial = []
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
        p_for = [b.outcome.p_for for b in blocks]
        decisive = int(np.argmax(p_for))
        p_against = min(1.0, len(blocks) * min(b.outcome.p_against for b in blocks))
        partial.append((claim, blocks, p_for[decisive], p_against, "", decisive))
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


def claim_rows(results: list[ClaimResult]) -> list[dict[str, Any]]:
    """claims.csv: one row per claim (block "all") and one per block."""
    rows = []
    for r in results:
        c = r.claim
        base = {
            "claim": c.name,
            "text": c.text,
            "statistic": c.statistic,
            "test": c.test,
            "direction": c.direction or "equivalent",
        }
        rows.append(
            {
                **base,
                "block": "all",
                "verdict": r.verdict,
                "p_holm": r.p_holm,
                "p_against_holm": r.p_against_holm,
                "p": r.p_for,
                "p_against": r.p_against,
                "note": r.note,
                **_group_columns(
                    r.blocks[r.decisive] if r.decisive is not None else None
                ),
            }
        )
        for b in r.blocks:
            rows.append(
                {
                    **base,
                    "block": cell_label(b.block),
                    "verdict": "",
                    "p_holm": math.nan,
                    "p_against_holm": math.nan,
                    "p": b.outcome.p_for if b.outcome else math.nan,
                    "p_against": b.outcome.p_against if b.outcome else math.nan,
                    "note": b.note,
                    **_group_columns(b),
                }
            )
    return rows


def _group_columns(block: BlockResult | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for i, key in enumerate(("a", "b")):
        g = block.groups[i] if block is not None and i < len(block.groups) else None
        out[f"{key}_label"] = g.label if g else ""
        out[f"{key}_n"] = g.n if g else 0
        out[f"{key}_mean"] = g.mean if g else math.nan
        out[f"{key}_ci95_low"] = g.low if g and g.low is not None else math.nan
        out[f"{key}_ci95_high"] = g.high if g and g.high is not None else math.nan
    o = block.outcome if block is not None else None
    out["effect_name"] = o.effect_name if o else ""
    out["effect"] = o.effect if o else math.nan
    out["decisive_block"] = cell_label(block.block) if block is not None else ""
    return out
