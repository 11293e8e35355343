"""Tables that fit the terminal, numbers rounded to what they can tell, run
ids printed short, and the one progress bar every command shows (`progress`).

A `fitted_table` keeps every column that identifies a row whole (never
wrapped, never cut): when the table is wider than the console, columns take
their short headers first, then the low-value columns are dropped, the
lowest value first. Intervals print as `74.6 ± 13.7`, rounded to the
interval's precision.
"""

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

ID_LENGTH = 8  # the shortest run id printed, as git prints 7 hex digits


def progress(
    console: Console, remaining: bool = False, quiet: bool = False
) -> Progress:
    """The commands' progress bar, gone when done: each task's description,
    its bar, done of total and the time taken (and left, with `remaining`);
    quiet: nothing shown."""
    columns: list[str | ProgressColumn] = [
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    ]
    if remaining:
        columns.append(TimeRemainingColumn())
    return Progress(*columns, console=console, transient=True, disable=quiet)


@dataclass(frozen=True)
class Column:
    """One column of a fitted table.

    key: the column identifies its rows (kept whole, never dropped).
    drop: 0 never dropped; otherwise dropped when the table does not fit,
        the highest number first.
    short: the header used when the table is too wide (default: `name`).
    """

    name: str
    justify: Literal["left", "right"] = "right"
    key: bool = False
    drop: int = 0
    short: str | None = None


def _table_width(widths: Sequence[int]) -> int:
    """Characters of a rich table with the default box and padding."""
    return sum(widths) + 3 * len(widths) + 1


def fitted_table(
    columns: Sequence[Column],
    rows: Iterable[Sequence[str]],
    width: int,
    title: str | None = None,
    caption: str | None = None,
) -> Table:
    """A rich Table of `rows` (one string per column) that fits `width`
    characters with its identifying columns whole."""
    rows = [list(r) for r in rows]
    cols = list(columns)
    headers = [c.name for c in cols]

    def natural(i: int, header: str) -> int:
        return max([len(header)] + [len(r[i]) for r in rows])

    keep = list(range(len(cols)))
    if _table_width([natural(i, headers[i]) for i in keep]) > width:
        headers = [c.short or c.name for c in cols]
    for i in sorted(
        (i for i, c in enumerate(cols) if c.drop), key=lambda i: -cols[i].drop
    ):
        if _table_width([natural(k, headers[k]) for k in keep]) <= width:
            break
        keep.remove(i)
    table = Table(title=title, caption=caption)
    for i in keep:
        c = cols[i]
        if c.key:
            w = natural(i, headers[i])
            table.add_column(headers[i], justify=c.justify, no_wrap=True, min_width=w)
        else:
            table.add_column(headers[i], justify=c.justify)
    for r in rows:
        table.add_row(*(r[i] for i in keep))
    return table


def decimals_for(error: float, digits: int = 3, most: int = 4) -> int:
    """Decimals that show `error` (> 0) with about `digits` significant
    digits, between 0 and `most`."""
    if not error > 0 or not math.isfinite(error):
        return most
    return min(most, max(0, digits - 1 - math.floor(math.log10(error))))


def interval(mean: float, half: float) -> str:
    """`mean ± half`, both rounded to the half width's precision."""
    d = decimals_for(half)
    return f"{mean:.{d}f} ± {half:.{d}f}"


def short_ids(ids: Iterable[str], least: int = ID_LENGTH) -> dict[str, str]:
    """Each id's shortest prefix (at least `least` characters) that no other
    id of `ids` starts with; an id that is a prefix of another stays whole."""
    ordered = sorted(set(ids))
    out = {}
    for k, rid in enumerate(ordered):
        neighbours = ordered[max(0, k - 1) : k] + ordered[k + 1 : k + 2]
        n = min(least, len(rid))
        for other in neighbours:
            common = len(os.path.commonprefix([rid, other]))
            n = max(n, min(common + 1, len(rid)))
        out[rid] = rid[:n]
    return out


def few(items: Sequence[str], shown: int = 4) -> str:
    """The first `shown` items joined by ', ', and how many more there are."""
    text = ", ".join(items[:shown])
    more = len(items) - shown
    return f"{text}, ... ({more} more)" if more > 0 else text
