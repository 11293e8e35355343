"""Runs read against their budget in stickle evaluations: a stored run's
cumulative evaluations, and `stickles sweep report`'s figures against them
(drawn by stickles.figures.evaluations)."""

from pathlib import Path

import numpy as np

from ..config import Experiment, loads_config
from ..figures.evaluations import plot_best_by_evaluations
from ..results.sweeps import run_configs
from ..strategies.budget import evaluations
from ..tomlio import build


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

    runs: the report's finished runs (stickles.results.records.StoredRun)."""
    configs = run_configs(store, record.sweep_id)
    evals = {r.run_id: run_evaluations(configs[r.run_id], r.generations) for r in runs}
    budgets = {
        loads_config(configs[r.run_id])["experiment"].get("evaluations") for r in runs
    }
    shapes = {tuple(e[:2]) for e in evals.values()}
    if not runs or (budgets == {None} and len(shapes) <= 1):
        return []
    files = []
    for key, values in record.spec.axes or ((None, (None,)),):
        series = [
            (
                "all runs" if key is None else f"{key.split('.')[-1]} = {r.cell[key]}",
                evals[r.run_id],
                r.best,
            )
            for value in values
            for r in runs
            if key is None or r.cell[key] == value
        ]
        name = f"best-by-{slug(key) if key else 'generation'}-evaluations.png"
        title = f"{record.name}: best by evaluations" + (f", by {key}" if key else "")
        files.append(plot_best_by_evaluations(series, folder / name, title, "sd"))
    return files
