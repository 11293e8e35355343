"""Claims as data: a file of findings, each a comparison over a sweep's grid
cells, loaded and validated (stickles.claims.verdicts evaluates them).
docs/claims.md describes the file and the verdicts.

    alpha = 0.05                          # family-wise, Holm over the claims
    [[claim]]
    name = "ns2-ends-better"
    text = "NS 2 ends better than NS 15"  # shown in the report
    statistic = "last_best"               # a per-run statistic (RUN_STATS)
    test = "welch"                        # see stickles.claims.inference
    direction = "greater"                 # a > b
    a = { "controller.ns" = 2 }           # a group: axis = value or [values]
    b = { "controller.ns" = 15 }
    where = { world = "rotating" }        # a filter on every group
    each = ["world", "body"]              # one test per combination; the
                                          # claim holds where it holds in each

Every error is one line naming the file, the claim and the key.
"""

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import Experiment, with_overrides
from ..errors import StickleError
from ..measures.runstats import RUN_STATS
from ..resources import resolve_named
from ..tomlio import dotted_items, read_toml
from . import inference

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
    for key, values in dotted_items(value):
        _check_key(key, where)
        values = values if isinstance(values, list) else [values]
        if not values:
            raise StickleError(f"{where}: {key!r}: empty group (no value listed)")
        for v in values:
            _check_value(key, v, f"{where}: {key!r}")
        out[key] = tuple(values)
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
    compares = inference.claim_test(test, f"{where}: key 'test'").compares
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
    if compares == inference.TWO_GROUP:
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
    if compares == inference.PAIRED:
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
    margin = _optional_number(
        table,
        "margin",
        where,
        lambda v: 0 < v < math.inf,
        "must be a finite number > 0",
    )
    ratio = _optional_number(
        table,
        "ratio_margin",
        where,
        lambda v: 1 < v < math.inf,
        "must be a finite number > 1",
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
