"""A sweep's per-run statistics summarised per grid cell, and the tables the
report shows: the cells, their gait, and a pivot of line axis x column axis
(NS x body) per value of the other axes (per world), the best of each
column marked.

Tables are `Grid`s (stickles.grid: plain strings) so that the console and
index.html show the same numbers. A mean with its 95% interval prints as `74.6 ± 13.7`,
rounded to the interval's precision (three significant digits of its half
width).
"""

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..figures.facets import facet_cells, line_axis
from ..grid import Grid, text_columns
from ..labels import short
from ..measures.runstats import RUN_STATS, RunStats
from ..stats import Interval, interval
from ..sweep.spec import SweepSpec

MEASURES = {
    "last_best": "last generation's best",
    "best_so_far": "best so far",
}


@dataclass(frozen=True)
class Summary(Interval):
    """A statistic over a cell's runs: how many runs have it, their mean and
    95% t interval (None below two runs), and the largest value."""

    top: float


@dataclass(frozen=True)
class CellSummary:
    cell: dict[str, Any]
    seeds: int
    planned: int
    stats: dict[str, Summary]


def summarise(values: list[float]) -> Summary:
    v = np.asarray(values, dtype=np.float64)
    v = v[~np.isnan(v)]
    i = interval(v)
    return Summary(i.n, i.mean, i.low, i.high, float(v.max()) if len(v) else math.nan)


def cell_summaries(spec: SweepSpec, runs: list[RunStats]) -> list[CellSummary]:
    """One summary per grid cell, in grid order (cells without runs too)."""
    out = []
    for cell in spec.cells():
        mine = [r for r in runs if r.cell == cell]
        stats = {k: summarise([r.values[k] for r in mine]) for k in RUN_STATS}
        out.append(CellSummary(cell, len(mine), len(spec.seeds), stats))
    return out


def fmt_interval(s: Interval, scale: float = 1.0) -> str:
    """`74.6 ± 13.7`: the mean rounded to the interval's precision; the mean
    alone (3 significant digits) without an interval; empty without runs."""
    if s.n == 0 or math.isnan(s.mean):
        return ""
    mean = s.mean * scale
    if s.low is None or s.high is None:
        return f"{mean:.3g}"
    half = (s.high - s.mean) * scale
    if half <= 0:
        return f"{mean:.3g} ± 0"
    digits = min(4, max(0, 2 - math.floor(math.log10(half))))
    return f"{mean:.{digits}f} ± {half:.{digits}f}"


def cell_grid(spec: SweepSpec, cells: list[CellSummary], title: str) -> Grid:
    keys = [k for k, _ in spec.axes]
    columns = [short(k) for k in keys] + [
        "seeds",
        "last best",
        "best so far",
        "half gen",
    ]
    rows = [
        [str(c.cell[k]) for k in keys]
        + [
            f"{c.seeds}/{c.planned}",
            fmt_interval(c.stats["last_best"]),
            fmt_interval(c.stats["best_so_far"]),
            fmt_interval(c.stats["half_gen"]),
        ]
        for c in cells
    ]
    return Grid(text_columns(columns, keys=len(keys)), rows, title)


GAIT_COLUMNS = (
    ("contact.knees", "knees"),
    ("contact.feet", "feet"),
    ("contact.arms", "arms"),
    ("contact.torso", "torso"),
    ("contact.head", "head"),
)
NARROW = 4  # the console shows the first NARROW contact columns


def _mean(s: Summary, scale: float = 1.0) -> str:
    return "" if s.n == 0 else f"{s.mean * scale:.2f}"


def gait_grid(
    spec: SweepSpec, cells: list[CellSummary], title: str, wide: bool = True
) -> Grid:
    """Contact shares (% of frames), pelvis steps and speed of the cells'
    final bests: means over seeds, and the largest pelvis step of any seed.
    wide=False: the columns that fit a terminal of 80 columns."""
    keys = [k for k, _ in spec.axes]
    contacts = GAIT_COLUMNS if wide else GAIT_COLUMNS[:NARROW]
    steps = [("pelvis_step_median", "step median")] if wide else []
    steps.append(("pelvis_step_p95", "step p95"))
    columns = [short(k) for k in keys] + [name for _, name in contacts]
    columns += [name for _, name in steps] + ["step max", "m/s"]
    rows = []
    for c in cells:
        s = c.stats
        top = s["pelvis_step_max"]
        rows.append(
            [str(c.cell[k]) for k in keys]
            + [_mean(s[k], 100.0) for k, _ in contacts]
            + [_mean(s[k]) for k, _ in steps]
            + ["" if top.n == 0 else f"{top.top:.2f}", _mean(s["mean_speed"])]
        )
    return Grid(
        text_columns(columns, keys=len(keys)),
        rows,
        title,
        note="knees ... head: % of frames in which the group touches the ground; "
        "step: the pelvis's move in one frame (m; max: the largest of any "
        "seed); m/s: score over duration",
    )


def pivot_grids(spec: SweepSpec, cells: list[CellSummary], measure: str) -> list[Grid]:
    """One pivot per combination of the axes other than the line and column
    axes: rows the line axis (NS), columns the column axis (body, else the
    last other axis); the best mean of each column marked."""
    line = line_axis(spec.axes)
    facet_keys, _ = facet_cells(spec.axes)
    if line is None or not facet_keys:
        return []
    column = "body" if "body" in facet_keys else facet_keys[-1]
    rest = [k for k in facet_keys if k != column]
    values = dict(spec.axes)
    grids = []
    for combo in itertools.product(*(values[k] for k in rest)):
        fixed = dict(zip(rest, combo, strict=True))
        rows, means = [], []
        for lv in values[line]:
            row, mrow = [str(lv)], []
            for cv in values[column]:
                cell = {**fixed, line: lv, column: cv}
                s = next(c for c in cells if c.cell == cell).stats[measure]
                row.append(fmt_interval(s))
                mrow.append(s.mean if s.n else -math.inf)
            rows.append(row)
            means.append(mrow)
        marked = set()
        grid = np.array(means, dtype=np.float64)
        for j in range(grid.shape[1]):
            if np.isfinite(grid[:, j]).any():
                marked.add((int(np.argmax(grid[:, j])), j + 1))
        where = ", ".join(str(v) for v in combo)
        title = f"{MEASURES[measure]} (m){': ' + where if where else ''}"
        grids.append(
            Grid(
                text_columns([short(line)] + [str(v) for v in values[column]]),
                rows,
                title,
                note=f"marked: the best {short(line)} of each {column}",
                marked=frozenset(marked),
            )
        )
    return grids
