"""A sweep's Figure 7, faceted: one panel per cell of the axes other than the
line axis (NS where the sweep varies it), one line per value of the line
axis: the mean over seeds of the best score by generation, with its 95%
Student t band (stickles.stats.interval at each generation).

With two facet axes the first gives the rows and the second the columns
(the paper sweep: a row per world, a column per body); the panels of a row
share their y axis. The measure is either each generation's best
("last generation's best" at the end) or the best so far.
"""

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..labels import cell_title, short
from ..stats import interval
from .colours import colour

Axes = Sequence[tuple[str, Sequence[Any]]]  # (dotted key, values) of a sweep
Curves = Sequence[tuple[dict[str, Any], np.ndarray]]  # (cell, best by gen (G,))
MEASURES = {
    "best": "best of each generation",
    "best_so_far": "best so far",
}


def line_axis(axes: Axes) -> str | None:
    """The axis drawn as lines: controller.ns if swept, else the first axis."""
    keys = [k for k, _ in axes]
    if "controller.ns" in keys:
        return "controller.ns"
    return keys[0] if keys else None


def line_values(axes: Axes) -> Sequence[Any]:
    """The values of the line axis ((None,): one line, where nothing is swept)."""
    line = line_axis(axes)
    return (None,) if line is None else dict(axes)[line]


def facet_cells(axes: Axes) -> tuple[list[str], list[dict[str, Any]]]:
    """The facet axes (all but the line axis) and their cells, in grid order."""
    line = line_axis(axes)
    facets = [(k, v) for k, v in axes if k != line]
    cells = [
        dict(zip([k for k, _ in facets], combo, strict=True))
        for combo in itertools.product(*(v for _, v in facets))
    ]
    return [k for k, _ in facets], cells


def in_cell(c: dict[str, Any], cell: dict[str, Any], line: str | None, value) -> bool:
    """Whether a run's grid cell `c` lies in facet `cell` at line-axis `value`."""
    return all(c.get(k) == v for k, v in cell.items()) and (
        line is None or c.get(line) == value
    )


def band(curves: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% t band by generation of curves of any lengths (a
    generation's interval over the curves that reach it; no band, low = high
    = mean, where only one does). Returns (mean, low, high), each (G,)."""
    width = max(len(c) for c in curves)
    grid = np.full((len(curves), width), np.nan)
    for i, c in enumerate(curves):
        grid[i, : len(c)] = c
    per = [interval(grid[:, g]) for g in range(width)]
    mean = np.array([i.mean for i in per])
    low = np.array([i.mean if i.low is None else i.low for i in per])
    high = np.array([i.mean if i.high is None else i.high for i in per])
    return mean, low, high


def panel_grid(facet_keys: list[str], axes: Axes, count: int) -> tuple[int, int]:
    """The (rows, columns) of `count` panels: the first facet axis's values
    by the second's with two facet axes, else up to 4 a row."""
    values = dict(axes)
    if len(facet_keys) == 2:
        return len(values[facet_keys[0]]), len(values[facet_keys[1]])
    cols = min(count, 4)
    return -(-count // cols), cols


def facet_figure(
    axes: Axes, curves: Curves, measure: str = "best", title: str = ""
) -> Figure:
    """The faceted figure of a sweep's finished runs (curves: each run's grid
    cell and best score by generation). measure: a key of MEASURES. Panels in
    facet-cell order; in each, one line per line-axis value with runs."""
    line = line_axis(axes)
    facet_keys, cells = facet_cells(axes)
    rows, cols = panel_grid(facet_keys, axes, len(cells))
    fig = Figure(figsize=(3.3 * cols, 2.6 * rows + 0.9), dpi=100)
    FigureCanvasAgg(fig)
    grid = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey="row")
    values = line_values(axes)
    handles: dict[str, Artist] = {}
    for i, cell in enumerate(cells):
        ax = grid[i // cols][i % cols]
        for j, value in enumerate(values):
            mine = [
                np.maximum.accumulate(c) if measure == "best_so_far" else c
                for cc, c in curves
                if in_cell(cc, cell, line, value)
            ]
            if not mine:
                continue
            mean, low, high = band(mine)
            gens = np.arange(len(mean))
            (h,) = ax.plot(gens, mean, color=colour(j), linewidth=1.4)
            ax.fill_between(gens, low, high, color=colour(j), alpha=0.18, linewidth=0)
            label = "all runs" if line is None else f"{short(line)} = {value}"
            handles.setdefault(label, h)
        ax.set_title(cell_title(cell, sep=" = "), fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        if i // cols == rows - 1 or i + cols >= len(cells):
            ax.set_xlabel("generation")
        if i % cols == 0:
            ax.set_ylabel("distance in +x (m)")
    for k in range(len(cells), rows * cols):
        grid[k // cols][k % cols].set_visible(False)
    fig.suptitle(
        f"{title}{MEASURES[measure]} by generation: mean over seeds, 95% t band",
        fontsize="large",
    )
    if handles:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="lower center",
            ncol=min(len(handles), 8),
            frameon=False,
        )
    fig.tight_layout(rect=(0, 0.07 if handles else 0, 1, 1))
    return fig
