"""Run ids printed short, lists cut short, and the one progress bar every
command shows (`progress`). Tables: stickles.grid.
"""

import os
from collections.abc import Iterable, Sequence

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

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
