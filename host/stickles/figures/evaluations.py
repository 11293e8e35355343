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

from ..config import Experiment, loads_config
from ..outputs import atomic
from ..strategies.budget import evaluations
from ..tomlio import build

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
            grid, mean, where="post", label=f"{label} (mean of {len(table)}, "
            f"{shade} shaded)"
        )
        ax.fill_between(grid, low, high, step="post", color=line.get_color(),
                        alpha=0.2, linewidth=0)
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


def run_evaluations(
    config: str, generations: int, where: str = "stored config"
) -> np.ndarray:
    """Cumulative evaluations (generations,) of a stored run's config JSON."""
    exp = build(Experiment, loads_config(config, where)["experiment"], where)
    return evaluations(exp, generations)


def sweep_figures(store, record, runs, folder: Path, slug) -> list[Path]:
    """`stickles sweep report`'s figures against evaluations, one per axis
    (best-by-KEY-evaluations.png), when the sweep sets a budget or its runs
    evaluate different numbers of stickles a generation; else none.

    runs: the report's finished runs (stickles.sweep.report.DoneRun)."""
    configs = dict(
        store.db.execute(
            "SELECT run_id, config FROM runs WHERE sweep_id = ?", (record.sweep_id,)
        ).fetchall()
    )
    evals = {r.run_id: run_evaluations(configs[r.run_id], len(r.stats)) for r in runs}
    budgets = {
        loads_config(configs[r.run_id])["experiment"].get("evaluations") for r in runs
    }
    shapes = {tuple(e[:2]) for e in evals.values()}
    if not runs or (budgets == {None} and len(shapes) <= 1):
        return []
    files = []
    for key, values in record.spec.axes or ((None, (None,)),):
        series = [
            ("all runs" if key is None else f"{key.split('.')[-1]} = {r.cell[key]}",
             evals[r.run_id], r.stats[:, 0])
            for value in values
            for r in runs
            if key is None or r.cell[key] == value
        ]
        name = f"best-by-{slug(key) if key else 'generation'}-evaluations.png"
        title = f"{record.name}: best by evaluations" + (f", by {key}" if key else "")
        files.append(plot_best_by_evaluations(series, folder / name, title, "sd"))
    return files
