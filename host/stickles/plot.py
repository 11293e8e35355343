"""The paper's Figure 7: the best score of each generation (matplotlib, Agg)."""

from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator


def plot_best_by_generation(
    series: Sequence[tuple[str, Sequence[float]]],
    path: str | Path,
    title: str = "Best movement (by generation)",
) -> Path:
    """Write a PNG with one line per (label, best score of generation 0, 1, ...).

    Scores are metres travelled in +x by the centre of mass.
    """
    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, best in series:
        ax.plot(range(len(best)), best, marker="o", markersize=3, label=label)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("best distance in +x (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if any(label for label, _ in series):
        ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)
