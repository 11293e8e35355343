"""A sweep's final scores at a glance: per grid cell, the mean over seeds of
the last generation's best (top panel) and of the best so far (bottom), with
95% Student t intervals. Cells are grouped on the x axis by the facet axes
(e.g. world then body), one marker per value of the line axis (NS), in the
colours of the faceted Figure 7.
"""

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..labels import cell_title, short
from ..stats import Interval
from .colours import colour
from .facets import Axes, facet_cells, in_cell, line_axis, line_values

PANELS = (("last_best", "last generation's best"), ("best_so_far", "best so far"))


def summary_figure(
    axes: Axes,
    cells: Sequence[tuple[dict[str, Any], Mapping[str, Interval]]],
    title: str = "",
) -> Figure:
    """cells: each grid cell and the intervals over its runs of its statistics
    (at least the keys of PANELS; n = 0: no runs, not drawn). Returns the
    two-panel figure."""
    line = line_axis(axes)
    _, facets = facet_cells(axes)
    values = line_values(axes)
    width = max(6.4, 0.9 * len(facets) * max(1, len(values)) ** 0.5 + 1.5)
    fig = Figure(figsize=(min(width, 18.0), 6.6), dpi=100)
    FigureCanvasAgg(fig)
    panels = fig.subplots(2, 1, sharex=True)
    step = 0.8 / max(1, len(values))
    for ax, (key, name) in zip(panels, PANELS, strict=True):
        for j, value in enumerate(values):
            xs, means = [], []
            errs: list[list[float]] = [[], []]
            for i, facet in enumerate(facets):
                for c, stats in cells:
                    s = stats[key]
                    if s.n == 0 or not in_cell(c, facet, line, value):
                        continue
                    xs.append(i - 0.4 + step * (j + 0.5))
                    means.append(s.mean)
                    errs[0].append(0.0 if s.low is None else s.mean - s.low)
                    errs[1].append(0.0 if s.high is None else s.high - s.mean)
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
        for i in range(1, len(facets)):
            ax.axvline(i - 0.5, color="0.85", linewidth=0.8)
    panels[1].set_xticks(
        range(len(facets)), [cell_title(c, join="\n") for c in facets], fontsize="small"
    )
    panels[1].set_xlim(-0.5, len(facets) - 0.5)
    fig.suptitle(f"{title}final best per cell: mean over seeds, 95% t interval")
    fig.legend(loc="lower center", ncol=min(max(1, len(values)), 8), frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig
