"""A quality-diversity archive as a heatmap, and its QD score and coverage by
evaluations.

    archive_figure   the descriptor grid coloured by each cell's best
                     distance (empty cells blank), named gaits marked at
                     their cells
    progress_figure  coverage and QD score by stickle evaluations, one line
                     per label (the mean over its runs, their min-max shaded)
"""

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..outputs import atomic
from .colours import colour

MARKERS = "os^DvP*X"
# where the i-th mark sits in its cell, in cell widths from the centre (marks
# of one cell stay apart)
OFFSETS = ((-0.25, 0.25), (0.25, 0.25), (-0.25, -0.25), (0.25, -0.25), (0, 0))


def archive_figure(
    grid: np.ndarray,
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    labels: tuple[str, str],
    marks: Sequence[tuple[str, float, float]] = (),
    title: str = "",
) -> Figure:
    """grid (x_bins, y_bins): best distance (m) of each cell, NaN where empty;
    x_range, y_range: the grid's extent in each descriptor; labels: the
    descriptors' names (x, y); marks: (name, x, y) points to label."""
    fig = Figure(figsize=(6.4, 5.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    g = np.ma.masked_invalid(np.asarray(grid, dtype=np.float64))
    xs = np.linspace(*x_range, g.shape[0] + 1)
    ys = np.linspace(*y_range, g.shape[1] + 1)
    mesh = ax.pcolormesh(xs, ys, g.T, cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label="best distance (m)")
    wx, wy = xs[1] - xs[0], ys[1] - ys[0]
    for i, (name, x, y) in enumerate(marks):
        dx, dy = OFFSETS[i % len(OFFSETS)]
        ax.plot(
            x + dx * wx,
            y + dy * wy,
            MARKERS[i % len(MARKERS)],
            color="white",
            markersize=7,
            markeredgecolor="black",
            label=name,
        )
    if marks:
        ax.legend(loc="upper right", fontsize="small", framealpha=0.8)
    ax.set_xlim(*x_range)
    ax.set_ylim(*y_range)
    ax.set_xlabel(f"{labels[0]} contact share")
    ax.set_ylabel(f"{labels[1]} contact share")
    filled = int(np.count_nonzero(~np.ma.getmaskarray(g)))
    ax.set_title(title or f"archive: {filled} of {g.size} cells")
    fig.tight_layout()
    return fig


def progress_figure(
    series: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
) -> Figure:
    """(label, evaluations (G,), coverage (runs, G), QD score (runs, G)) per
    line: coverage (share of cells filled) left, QD score right."""
    fig = Figure(figsize=(9.6, 4.2 + 0.2 * ((len(series) + 1) // 2)), dpi=100)
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
    for i, (label, spent, coverage, score) in enumerate(series):
        for ax, values in ((left, coverage), (right, score)):
            v = np.atleast_2d(values)
            c = colour(i)
            ax.plot(spent, v.mean(axis=0), color=c, label=label)
            if v.shape[0] > 1:
                ax.fill_between(
                    spent, v.min(axis=0), v.max(axis=0), color=c, alpha=0.2, linewidth=0
                )
    left.set_ylabel("coverage (share of cells)")
    right.set_ylabel("QD score (m)")
    for ax in (left, right):
        ax.set_xlabel("stickle evaluations")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    rows = (len(series) + 1) // 2
    fig.subplots_adjust(bottom=0.14 + 0.05 * rows)
    handles, labels = left.get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="lower center", ncol=2, fontsize="small", frameon=False
    )
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write a figure (PNG, or any format matplotlib knows by the suffix),
    atomically."""
    with atomic(path) as tmp:
        fig.savefig(tmp)
    return Path(path)
