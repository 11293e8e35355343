"""A sweep's final scores at a glance: per grid cell, the mean over seeds of
the last generation's best (top panel) and of the best so far (bottom), with
95% Student t intervals. Cells are grouped on the x axis by the facet axes
(e.g. world then body), one marker per value of the line axis (NS), in the
colours of the faceted Figure 7.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..labels import cell_title, short
from ..stats import mean_interval
from .colours import colour
from .facets import Axes, facet_cells, line_axis

PANELS = (("last_best", "last generation's best"), ("best_so_far", "best so far"))


def summary_figure(
    axes: Axes,
    runs: Sequence[tuple[dict[str, Any], dict[str, float]]],
    title: str = "",
) -> Figure:
    """runs: each finished run's grid cell and statistics (at least the keys
    of PANELS). Returns the two-panel figure."""
    line = line_axis(axes)
    _, cells = facet_cells(axes)
    values = dict(axes).get(line, (None,))
    width = max(6.4, 0.9 * len(cells) * max(1, len(values)) ** 0.5 + 1.5)
    fig = Figure(figsize=(min(width, 18.0), 6.6), dpi=100)
    FigureCanvasAgg(fig)
    panels = fig.subplots(2, 1, sharex=True)
    step = 0.8 / max(1, len(values))
    for ax, (key, name) in zip(panels, PANELS, strict=True):
        for j, value in enumerate(values):
            xs, means, errs = [], [], [[], []]
            for i, cell in enumerate(cells):
                v = [
                    s[key]
                    for c, s in runs
                    if all(c.get(k) == x for k, x in cell.items())
                    and (line is None or c.get(line) == value)
                ]
                if not v:
                    continue
                mean, low, high = mean_interval(v)
                xs.append(i - 0.4 + step * (j + 0.5))
                means.append(mean)
                errs[0].append(0.0 if low is None else mean - low)
                errs[1].append(0.0 if high is None else high - mean)
            label = "all runs" if line is None else f"{short(line)} = {value}"
            ax.errorbar(
                xs,
                means,
                yerr=np.array(errs),
                fmt="o",
                markersize=4,
                capsize=2,
                color=colour(j),
                label=label if key == PANELS[0][0] else None,
            )
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, axis="y", alpha=0.3)
        for i in range(1, len(cells)):
            ax.axvline(i - 0.5, color="0.85", linewidth=0.8)
    panels[1].set_xticks(
        range(len(cells)), [cell_title(c, join="\n") for c in cells], fontsize="small"
    )
    panels[1].set_xlim(-0.5, len(cells) - 0.5)
    fig.suptitle(f"{title}final best per cell: mean over seeds, 95% t interval")
    fig.legend(loc="lower center", ncol=min(max(1, len(values)), 8), frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig
