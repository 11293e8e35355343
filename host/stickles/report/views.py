"""The claims' verdicts as text: a Grid (stickles.grid) for the report's
tables and index.html, or one paragraph per claim for the console."""

import math

from rich.text import Text

from ..claims.verdicts import BlockResult, ClaimResult, Group
from ..grid import Grid, text_columns
from ..labels import block_label
from .cells import fmt_interval

STYLE = {"reproduced": "green", "refuted": "red", "inconclusive": "yellow"}


def fmt_p(p: float) -> str:
    """A p-value with 2-3 significant digits; '< 0.0001' below that."""
    if math.isnan(p):
        return ""
    return "< 0.0001" if p < 1e-4 else f"{p:.2g}" if p < 0.01 else f"{p:.3f}"


def group_text(g: Group, binomial: bool) -> str:
    """`74.6 ± 13.7 (n=8)`; a binomial share as `0.86 [0.78, 0.92] of 128`."""
    if binomial:
        if g.n == 0:
            return f"{g.mean:.2f}"
        return f"{g.mean:.2f} [{g.low:.2f}, {g.high:.2f}] of {g.n}"
    if g.n == 0:
        return "no runs"
    return f"{fmt_interval(g)} (n={g.n})"


def _decisive(r: ClaimResult) -> BlockResult | None:
    return r.blocks[r.decisive] if r.decisive is not None else None


def _block_where(r: ClaimResult, block: BlockResult) -> str:
    where = block_label(block.block)
    return f"{where} (worst of {len(r.blocks)})" if len(r.blocks) > 1 else where


def _groups_line(c, block: BlockResult) -> str:
    a, b = block.groups
    if c.test == "binomial":
        rule = f">= {c.at_least:g}" if c.at_least is not None else f"<= {c.at_most:g}"
        return (
            f"{c.statistic} {rule} in {group_text(a, True)} runs, claimed "
            f"{c.direction} than {c.share:g}"
        )
    if c.test in ("paired-t", "wilcoxon"):
        return f"{a.label} {group_text(a, False)} vs {b.label} {group_text(b, False)}"
    return f"{c.statistic} a {group_text(a, False)} vs b {group_text(b, False)}"


def verdict_rule(alpha: float) -> str:
    return (
        f"reproduced: Holm-adjusted p < {alpha} in the claimed direction; refuted: "
        f"Holm-adjusted p < {alpha} against it; else inconclusive. A claim over "
        "several blocks must hold in each: its p is its worst block's (shown)."
    )


def claims_grid(results: list[ClaimResult], alpha: float) -> Grid:
    """One row per claim: its words, the verdict, the Holm-adjusted p-values,
    the effect and the decisive block's groups."""
    columns = [
        "claim",
        "verdict",
        "p for",
        "p against",
        "effect",
        "test",
        "block",
        "a",
        "b",
        "note",
    ]
    rows = []
    for r in results:
        c, block = r.claim, _decisive(r)
        cells = ["", c.test, "", "", ""]
        if block is not None and block.outcome is not None:
            binomial = c.test == "binomial"
            o = block.outcome
            cells = [
                f"{o.effect_name} = {o.effect:.2f}",
                c.test,
                _block_where(r, block),
                group_text(block.groups[0], binomial),
                group_text(block.groups[1], binomial),
            ]
        rows.append(
            [
                f"{c.name}: {c.text}",
                r.verdict,
                fmt_p(r.p_holm),
                fmt_p(r.p_against_holm),
                *cells,
                r.note,
            ]
        )
    return Grid(
        text_columns(columns, wrap=("claim", "block", "a", "b", "note")),
        rows,
        "claims (p: Holm-adjusted)",
        note=verdict_rule(alpha),
    )


def claims_text(results: list[ClaimResult], alpha: float, source: str) -> list[Text]:
    """The verdicts for the console: a count line, then one paragraph per
    claim (verdict, name, Holm p, effect, the decisive block's groups)."""
    counts = {
        v: sum(r.verdict == v for r in results)
        for v in dict.fromkeys(r.verdict for r in results)
    }
    head = ", ".join(f"{n} {v}" for v, n in counts.items())
    out = [Text(f"claims ({source}): {head}", style="bold")]
    for r in results:
        c, block = r.claim, _decisive(r)
        line = Text("  ")
        line.append(r.verdict, style=STYLE.get(r.verdict, "dim"))
        line.append(f"  {c.name}")
        if block is not None and block.outcome is not None:
            o = block.outcome
            line.append(
                f": p {fmt_p(r.p_holm)} for, {fmt_p(r.p_against_holm)} against "
                f"(Holm), {o.effect_name} = {o.effect:.2f}; "
                f"{_block_where(r, block)}: {_groups_line(c, block)}"
            )
        if r.note:
            line.append(f" ({r.note})")
        out.append(line)
    out.append(Text(verdict_rule(alpha), style="dim"))
    return out
