"""`stickles plot`: the paper's Figure 7 for many stored runs at once.

Each run is labelled by what differs in its configuration from the others
(e.g. NS=3 against NS=15); runs that differ only by seed share a label and are
drawn as their mean with the spread shaded. A sweep's results file (given
alone) is drawn faceted instead, as `stickles sweep report` draws it: one
panel per cell of the axes other than NS, one line per NS.
"""

from pathlib import Path

import numpy as np

from ..config import loads_config
from ..errors import StickleError
from ..figures.evaluations import plot_best_by_evaluations
from ..figures.facets import facet_figure
from ..figures.figure7 import plot_best_by_generation
from ..labels import X_AXES, cell_label, part
from ..outputs import FIGURE, atomic, check_file, make_parents
from ..results.store import Store, open_store
from ..results.sweeps import done_runs
from ..sweep.store import sweeps
from ..tomlio import dotted_items
from .budgets import run_evaluations

BY_EVALUATIONS = "Best movement (by stickle evaluations)"

_IGNORED = {"seed", "generations", "evaluations"}


def _flatten(table: dict) -> dict[str, object]:
    return {k: v for k, v in dotted_items(table) if k not in _IGNORED}


def labels_by_difference(configs: list[dict[str, object]]) -> list[str]:
    """One label per flattened config: the keys whose values differ between
    configs (all keys that describe the run when none differ)."""
    keys = sorted({k for c in configs for k in c})
    differing = [k for k in keys if len({repr(c.get(k)) for c in configs}) > 1]
    shown = differing or [k for k in ("controller.ns", "world", "body") if k in keys]

    return [", ".join(part(k, c.get(k)) for k in shown) for c in configs]


def plot_runs(
    paths: list[str | Path],
    out: str | Path,
    force: bool = False,
    x: str = "generation",
) -> tuple[Path, list[str]]:
    """Plot best-by-generation (x "evaluations": against stickle evaluations)
    of every run in `paths` (run folders or results files) into `out` (a .png,
    .pdf or .svg; force: replace a file of another kind); a sweep's file
    alone is faceted. Returns the path and the label of each run."""
    if x not in X_AXES:
        raise StickleError(f"--x must be {' or '.join(X_AXES)}, got {x!r}")
    if not paths:
        raise StickleError("give at least one run folder or results file")
    target = check_file(out, FIGURE, "--out", force)
    if len(paths) == 1 and x == "generation":
        with open_store(paths[0]) as store:
            faceted = _plot_sweep(store, target)
        if faceted is not None:
            return faceted
    configs, series, evals = [], [], []
    for path in paths:
        with open_store(path) as store:
            for info in store.runs():
                gens = store.generations(info.run_id)
                if not gens:
                    continue
                where = f"{path}: run {info.run_id}"
                configs.append(_flatten(loads_config(info.config, where)["experiment"]))
                series.append([g.best for g in gens])
                evals.append(run_evaluations(info.config, len(gens), where))
    if not series:
        raise StickleError(f"no finished generation in {', '.join(map(str, paths))}")
    labels = labels_by_difference(configs)
    make_parents(target)
    if x == "evaluations":
        runs = [
            (label, e, np.asarray(s))
            for label, e, s in zip(labels, evals, series, strict=True)
        ]
        return plot_best_by_evaluations(runs, target, BY_EVALUATIONS), labels
    path = plot_best_by_generation(list(zip(labels, series, strict=True)), target)
    return path, labels


def _plot_sweep(store: Store, out: Path) -> tuple[Path, list[str]] | None:
    """The faceted Figure 7 of the file's only sweep (None where the file
    holds no sweep, or several); labels: each run's grid cell."""
    found = sweeps(store)
    if len(found) != 1:
        return None
    record = found[0]
    runs = done_runs(store, record.sweep_id)
    if not runs:
        raise StickleError(f"{store.path}: sweep {record.name!r} has no finished run")
    curves = [(r.cell, r.best) for r in runs]
    fig = facet_figure(record.spec.axes, curves, "best", f"{record.name}: ")
    make_parents(out)
    with atomic(out) as tmp:
        fig.savefig(tmp)
    return Path(out), [cell_label(r.cell) for r in runs]
