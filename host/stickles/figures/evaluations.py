"""Best score against stickle evaluations, for runs whose strategies evaluate
different numbers of stickles a generation (matplotlib, Agg).

A run's curve is a step function: at e evaluations, the best score of the
last generation finished within e (none before its first generation ends).
Runs that share a label are drawn as their mean over the runs that have a
value there, shaded min to max (`stickles plot`) or one standard deviation
each side (`stickles sweep report`).
"""

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..outputs import atomic

Series = tuple[str, np.ndarray, np.ndarray]  # label, evaluations (G,), best (G,)


def at_evaluations(evals: np.ndarray, best: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """best (G,) of generations ending at evals (G,), increasing, read at grid
    (K,) as a step function: NaN before evals[0]."""
    i = np.searchsorted(evals, grid, side="right") - 1
    return np.where(i >= 0, np.asarray(best, np.float64)[np.maximum(i, 0)], np.nan)


def grouped(series: Sequence[Series]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """label -> (grid (K,), table (runs, K)): every run of the label read at
    the union of their evaluation counts, in the order labels first appear."""
    labels: dict[str, list[Series]] = {}
    for s in series:
        labels.setdefault(s[0], []).append(s)
    out = {}
    for label, runs in labels.items():
        grid = np.unique(np.concatenate([np.asarray(r[1]) for r in runs]))
        out[label] = grid, np.array([at_evaluations(r[1], r[2], grid) for r in runs])
    return out


def best_by_evaluations_figure(
    series: Sequence[Series], title: str, spread: str = "min-max"
) -> Figure:
    """One line per label (in order), its runs' mean; spread: "min-max" or
    "sd" (one standard deviation each side) shaded where runs share a label."""
    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, (grid, table) in grouped(series).items():
        if len(table) == 1:
            ax.step(grid, table[0], where="post", label=label)
            continue
        with np.errstate(invalid="ignore"):
            mean = np.nanmean(table, axis=0)
            if spread == "sd":
                dev = np.nanstd(table, axis=0)
                low, high = mean - dev, mean + dev
            else:
                low, high = np.nanmin(table, axis=0), np.nanmax(table, axis=0)
        shade = "min-max" if spread != "sd" else "± sd"
        (line,) = ax.step(
            grid,
            mean,
            where="post",
            label=f"{label} (mean of {len(table)}, {shade} shaded)",
        )
        ax.fill_between(
            grid, low, high, step="post", color=line.get_color(), alpha=0.2, linewidth=0
        )
    ax.set_xlabel("stickle evaluations")
    ax.set_ylabel("best distance in +x (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if any(s[0] for s in series):
        ax.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    return fig


def plot_best_by_evaluations(
    series: Sequence[Series], path: str | Path, title: str, spread: str = "min-max"
) -> Path:
    """Write `best_by_evaluations_figure` (PNG, or any suffix matplotlib knows)."""
    with atomic(path) as tmp:
        best_by_evaluations_figure(series, title, spread).savefig(tmp)
    return Path(path)
