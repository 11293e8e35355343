"""How a grid cell and an axis key are named: the same words in every table,
figure and CSV of a sweep, a report and `stickles plot`, and a time span as
status lines print it.

    short        an axis key's short name: NS for controller.ns, else the key's
                 last part (ga.top_k reads top_k, world.max_joint_speed
                 max_joint_speed)
    part         one key and its value, `NS=2`; a world or a body by its name
    cell_title   a cell's parts joined, for titles and legends
    block_label  a claim's block, `NS=2, world=rotating`
    cell_label   a cell's full key, `controller.ns=2,world=rotating`, as the
                 CSVs and the verdicts write it
    duration     a time span, `42 s`, `12.5 min`, `3.1 h`
    plural       a count and its noun, `1 run`, `3 runs`
    TABLES       the tables of a results file (`stickles export --table`)
    X_AXES       what `stickles plot --x` draws against
"""

from typing import Any

SHORT = {"controller.ns": "NS"}
TABLES = ("runs", "generations", "cells")
X_AXES = ("generation", "evaluations")
BY_NAME = ("world", "body")  # keys whose value names a file: shown alone, matched


def plural(n: int, word: str) -> str:
    """`1 run`, `3 runs`: the count with its noun, in every message."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def short(key: str) -> str:
    """`NS` for controller.ns, else the last part of the dotted key."""
    return SHORT.get(key, key.split(".")[-1])


def part(key: str, value: Any, sep: str = "=") -> str:
    """`NS=2` (sep between the short key and the value); `rotating` for a
    world or body."""
    return str(value) if key in BY_NAME else f"{short(key)}{sep}{value}"


def cell_title(
    cell: dict[str, Any], join: str = ", ", sep: str = "=", empty: str = "all runs"
) -> str:
    """The cell's parts joined by `join` (`empty` for the empty cell)."""
    return join.join(part(k, v, sep) for k, v in cell.items()) or empty


def block_label(block: dict[str, Any]) -> str:
    """`NS=2, world=rotating` ('all' for the whole selection)."""
    return ", ".join(f"{short(k)}={v}" for k, v in block.items()) or "all"


def cell_label(cell: dict[str, Any]) -> str:
    """`controller.ns=2,world=rotating` (`base` for the empty grid)."""
    return ",".join(f"{k}={v}" for k, v in cell.items()) or "base"


def duration(seconds: float) -> str:
    """`42 s`, `12.5 min` or `3.1 h`: a time span as status lines print it."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"
