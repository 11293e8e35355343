"""The paper's Figure 7: the best score of each generation, for one run or a
few labelled runs (`stickles evolve` writes it as best-by-generation.png).

One line per label. Runs that share a label (the same configuration with
other seeds) are drawn as one line, their mean, with their min-max spread
shaded; past the end of a shorter run, the mean is over the runs still going.
"""

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..outputs import atomic

TITLE = "Best movement (by generation)"


def group_runs(
    series: Sequence[tuple[str, Sequence[float]]],
) -> dict[str, np.ndarray]:
    """Label -> (n_runs, generations) best scores, NaN past a run's end, in the
    order the labels first appear."""
    groups: dict[str, list[np.ndarray]] = {}
    for label, best in series:
        groups.setdefault(label, []).append(np.asarray(best, dtype=np.float64))
    out = {}
    for label, runs in groups.items():
        table = np.full((len(runs), max(len(r) for r in runs)), np.nan)
        for i, r in enumerate(runs):
            table[i, : len(r)] = r
        out[label] = table
    return out


def best_by_generation_figure(
    series: Sequence[tuple[str, Sequence[float]]], title: str = TITLE
) -> Figure:
    """The figure of (label, best score of generation 0, 1, ...) pairs: one line
    per label (Axes lines in label order), a shaded spread per shared label."""
    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, table in group_runs(series).items():
        gens = np.arange(table.shape[1])
        if len(table) == 1:
            ax.plot(gens, table[0], marker="o", markersize=3, label=label)
            continue
        (line,) = ax.plot(
            gens,
            np.nanmean(table, axis=0),
            label=f"{label} (mean of {len(table)}, min-max shaded)",
        )
        ax.fill_between(
            gens,
            np.nanmin(table, axis=0),
            np.nanmax(table, axis=0),
            color=line.get_color(),
            alpha=0.2,
            linewidth=0,
        )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("best distance in +x (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if any(label for label, _ in series):
        ax.legend(loc="lower right")
    fig.tight_layout()
    return fig


def plot_best_by_generation(
    series: Sequence[tuple[str, Sequence[float]]],
    path: str | Path,
    title: str = TITLE,
) -> Path:
    """Write the figure (PNG, or any format matplotlib knows by the suffix).

    series: (label, best score of generation 0, 1, ...) per run, scores in
    metres travelled in +x by the centre of mass; labels such as "NS=3".
    """
    with atomic(path) as tmp:
        best_by_generation_figure(series, title).savefig(tmp)
    return Path(path)
