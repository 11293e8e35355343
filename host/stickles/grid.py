"""The one table model, `Grid` (columns, rows of text, marks, a note), and
two of its renderers: for the terminal (`terminal_table`, a rich Table that
fits the console) and as Markdown (`markdown`). The report's index.html
renders the same Grid (stickles.report.page.grid_html).

The terminal fits a table by one rule: when it is wider than the console,
columns take their short headers first, then the columns with a drop rank
are dropped, the highest rank first, until it fits; a dropped column that
holds one value in every row (`Column.fixed`) is named in the caption with
it. Columns that identify a row (`key`) are never dropped, and never wrap
unless they hold long text (`wrap`): where the table still does not fit,
the other columns wrap. A marked cell gets a trailing `*`.
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

from rich import box
from rich.table import Table


@dataclass(frozen=True)
class Column:
    """One column of a Grid.

    key: the column identifies its rows (kept whole, never dropped).
    drop: 0 never dropped; otherwise dropped when the table does not fit,
        the highest number first.
    short: the header used when the table is too wide (default: `name`).
    wrap: long text that may wrap (on the page too).
    fixed: the one value of every row, named in the caption when dropped.
    """

    name: str
    justify: Literal["left", "right"] = "right"
    key: bool = False
    drop: int = 0
    short: str | None = None
    wrap: bool = False
    fixed: str | None = None


def text_columns(
    names: Iterable[str], keys: int = 1, wrap: Sequence[str] = ()
) -> tuple[Column, ...]:
    """Columns named `names`: the first `keys` identify a row (left-aligned),
    those named in `wrap` hold long text, the rest numbers (right-aligned)."""
    return tuple(
        Column(name, "left", key=True, wrap=name in wrap)
        if j < keys
        else Column(name, "left", wrap=True)
        if name in wrap
        else Column(name)
        for j, name in enumerate(names)
    )


@dataclass(frozen=True)
class Grid:
    """A table: columns, rows of text (one string per column), a title
    (empty: none); `marked` holds the (row, column) positions to highlight;
    `note` explains the marks (the caption)."""

    columns: tuple[Column, ...]
    rows: list[list[str]]
    title: str = ""
    note: str = ""
    marked: frozenset[tuple[int, int]] = field(default_factory=frozenset)

    @property
    def names(self) -> list[str]:
        """The column headers."""
        return [c.name for c in self.columns]

    def dropping_fixed(self) -> "Grid":
        """This grid with its value columns (neither key nor long text) that
        hold one value in every row dropped first when it does not fit, the
        leftmost first, each named in the caption when dropped."""
        fixed = [
            j
            for j, c in enumerate(self.columns)
            if not (c.key or c.wrap) and len({row[j] for row in self.rows}) == 1
        ]
        columns = list(self.columns)
        for rank, j in enumerate(reversed(fixed), start=1):
            columns[j] = replace(columns[j], drop=rank, fixed=self.rows[0][j])
        return replace(self, columns=tuple(columns))


def _cells(grid: Grid) -> list[list[str]]:
    """The rows' text with a trailing `*` on each marked cell."""
    return [
        [f"{text}*" if (i, j) in grid.marked else text for j, text in enumerate(row)]
        for i, row in enumerate(grid.rows)
    ]


def terminal_table(grid: Grid, width: int | None = None, rules: bool = True) -> Table:
    """A rich Table of `grid` that fits `width` characters (None: as it
    comes) by the module's rule. rules: the default box with vertical rules;
    False: a header rule alone, no padding at the edges."""
    rows = _cells(grid)
    cols = grid.columns
    headers = [c.name for c in cols]

    def natural(j: int) -> int:
        return max([len(headers[j])] + [len(r[j]) for r in rows])

    def fits(keep: list[int]) -> bool:
        chrome = 3 * len(keep) + 1 if rules else 2 * len(keep)
        return width is None or sum(natural(j) for j in keep) + chrome <= width

    keep = list(range(len(cols)))
    if not fits(keep):
        headers = [c.short or c.name for c in cols]
    notes = [grid.note] if grid.note else []
    for j in sorted(
        (j for j, c in enumerate(cols) if c.drop), key=lambda j: -cols[j].drop
    ):
        if fits(keep):
            break
        keep.remove(j)
        if cols[j].fixed is not None:
            notes.append(f"{cols[j].name}: {cols[j].fixed} in every row")
    table = Table(
        title=grid.title or None,
        caption="; ".join(notes) or None,
        box=box.HEAVY_HEAD if rules else box.SIMPLE_HEAD,
        pad_edge=rules,
        collapse_padding=not rules,
    )
    for j in keep:
        c = cols[j]
        if c.key and not c.wrap:
            table.add_column(
                headers[j], justify=c.justify, no_wrap=True, min_width=natural(j)
            )
        else:
            table.add_column(headers[j], justify=c.justify)
    for r in rows:
        table.add_row(*(r[j] for j in keep))
    return table


def markdown(grid: Grid) -> str:
    """The grid as a Markdown table (a marked cell gets a trailing `*`),
    after its title and before its note, each a paragraph of its own; no
    trailing newline."""
    lines = [grid.title, ""] if grid.title else []
    lines.append("| " + " | ".join(grid.names) + " |")
    lines.append(
        "| "
        + " | ".join("---:" if c.justify == "right" else "---" for c in grid.columns)
        + " |"
    )
    lines += ["| " + " | ".join(row) + " |" for row in _cells(grid)]
    if grid.note:
        lines += ["", grid.note]
    return "\n".join(lines)
