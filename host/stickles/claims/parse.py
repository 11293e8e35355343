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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import ranges
from ..config import Experiment, with_overrides
from ..errors import StickleError
from ..labels import BY_NAME
from ..measures.runstats import RUN_STATS
from ..ranges import problems
from ..resources import resolve_named
from ..tomlio import build, dotted_items, read_toml
from . import inference

_MISSING = object()

Selector = dict[str, tuple[Any, ...]]


@dataclass(frozen=True)
class Claim:
    """One validated claim (see the module docstring), built from its
    [[claim]] table by tomlio.build; a, b and where as written until
    `parse_claim` resolves them."""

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

    def check(self) -> list[tuple[str, str]]:
        return problems(self, ranges.CLAIM)


@dataclass(frozen=True)
class ClaimsTable:
    """A claims file's top level as written (its [[claim]] tables not yet
    built)."""

    alpha: float = 0.05
    claim: list[Any] | None = None

    def check(self) -> list[tuple[str, str]]:
        if not self.claim:
            return [("claim", "missing: give [[claim]] tables")]
        return problems(self, ranges.CLAIMS)


@dataclass(frozen=True)
class ClaimsFile:
    path: Path
    alpha: float
    claims: tuple[Claim, ...]


def _check_value(key: str, value: Any, where: str) -> None:
    """A value a cell could have for `key`; one line if not."""
    if key in BY_NAME:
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


def _selector(value: dict[str, Any], where: str) -> Selector:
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


def _rules(c: Claim) -> list[tuple[bool, str, str]]:
    """(broken, key, what follows the key) for each rule between a claim's
    keys, in the order they are checked."""
    compares = inference.TESTS[c.test].compares
    two, paired = compares == inference.TWO_GROUP, compares == inference.PAIRED
    tost, binomial = c.test == "tost", c.test == "binomial"
    groups = f"(test {c.test!r} compares groups a and b)"
    return [
        (
            tost and c.direction is not None,
            "direction",
            ": an equivalence test has none",
        ),
        (
            not tost and c.direction not in ("greater", "less"),
            "direction",
            f" must be 'greater' or 'less', got {c.direction!r}",
        ),
        (two and not c.a, "a", f": empty group {groups}"),
        (two and not c.b, "b", f": empty group {groups}"),
        (two and c.a == c.b, "b", ": the same group as 'a'"),
        (
            not two and bool(c.a),
            "a",
            f": test {c.test!r} takes one group, given by 'where'",
        ),
        (
            not two and bool(c.b),
            "b",
            f": test {c.test!r} takes one group, given by 'where'",
        ),
        (
            paired and c.baseline is None,
            "baseline",
            f" missing (test {c.test!r} compares each run's statistic with "
            "its baseline)",
        ),
        (paired and c.baseline == c.statistic, "baseline", ": the same as 'statistic'"),
        (
            not paired and c.baseline is not None,
            "baseline",
            ": only a paired test has one",
        ),
        (
            tost and (c.margin is None) == (c.ratio_margin is None),
            "margin",
            ": an equivalence test needs one of 'margin' and 'ratio_margin'",
        ),
        (
            not tost and (c.margin, c.ratio_margin) != (None, None),
            "margin",
            ": only test 'tost' has one",
        ),
        (
            binomial and (c.at_least is None) == (c.at_most is None),
            "at_least",
            ": a binomial test needs one of 'at_least' and 'at_most' (when a "
            "run counts)",
        ),
        (binomial and c.share is None, "share", " missing (the claimed share of runs)"),
        (
            not binomial and (c.at_least, c.at_most, c.share) != (None, None, None),
            "share",
            ": only test 'binomial' has at_least, at_most and share",
        ),
    ]


def parse_claim(table: Any, where: str) -> Claim:
    """One [[claim]] table: built by tomlio.build, its test, statistics and
    groups resolved, the rules between its keys checked."""
    if not isinstance(table, dict):
        raise StickleError(f"{where}: each [[claim]] must be a table")
    name = table.get("name")
    if not isinstance(name, str) or not name:
        raise StickleError(f"{where}: key 'name' missing or not a string")
    where = f"{where}: claim {name!r}"
    if "test" in table:  # before its type: an error naming the known tests
        inference.claim_test(table["test"], f"{where}: key 'test'")
    claim = build(Claim, {"text": name, **table}, where)
    for key in ("statistic", "baseline"):
        value = getattr(claim, key)
        if value is not None and value not in RUN_STATS:
            raise StickleError(
                f"{where}: key {key!r}: unknown statistic {value!r} "
                f"(known: {', '.join(RUN_STATS)})"
            )
    for k in claim.each:
        _check_key(k, f"{where}: key 'each'")
    groups = {
        k: _selector(getattr(claim, k), f"{where}: key {k!r}")
        for k in ("a", "b", "where")
    }
    claim = dataclasses.replace(claim, **groups)
    for broken, key, problem in _rules(claim):
        if broken:
            raise StickleError(f"{where}: key {key!r}{problem}")
    return claim


def parse_claims(table: dict[str, Any], path: Path) -> ClaimsFile:
    top = build(ClaimsTable, table, str(path))
    claims = tuple(parse_claim(c, str(path)) for c in top.claim or ())
    names = [c.name for c in claims]
    for n in names:
        if names.count(n) > 1:
            raise StickleError(f"{path}: claim {n!r}: the name appears twice")
    return ClaimsFile(path, top.alpha, claims)


def load_claims(name_or_path: str | Path) -> ClaimsFile:
    """A claims file by path or shipped name (`paper`).

    Args:
        name_or_path: The shipped `paper`, or the path of a `.toml` claims file.
    """
    path = resolve_named("claims", name_or_path)
    return parse_claims(read_toml(path), path)
