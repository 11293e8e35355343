"""A results file's tables, read without re-simulating anything: as rows (the
report's CSV and Parquet files, `stickles export`) and as pandas DataFrames
(`runs`, `generations`, `cells`; pandas is the `analysis` extra).

Any results file: a sweep's (its axes become columns, one per axis, and
`sweep` names a sweep in a file holding several) or a single run's
`run.db` (no axes; `cells` needs a sweep). Columns:

    runs         run_id, name, status, AXES..., seed, engine, precision,
                 host, generations (written so far), the PROGRESS_STATS of
                 stickles.measures.runstats (gen0_best, last_best, best_so_far,
                 half_gen, ...), and kernel_seconds, host_seconds, created,
                 updated
    generations  run_id, AXES..., seed, gen, best, mean, median, worst,
                 best_so_far, best_index, eval_seconds, host_seconds
    cells        AXES..., seeds (finished), planned_seeds, and _mean,
                 _ci95_low, _ci95_high for each of the PROGRESS_STATS (Student t
                 over the finished seeds)

A run still running or interrupted is in `runs` and `generations` with the
generations it has written; `cells` summarises the finished runs only.
"""

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import StickleError
from ..labels import TABLES, cell_label
from ..measures.runstats import PROGRESS_STATS, RUN_STATS, RunStats, progress_stats
from ..results.records import StoredRun
from ..results.store import Store, open_store
from ..results.sweeps import written_cells
from ..sweep.spec import SweepSpec, expand
from ..sweep.store import SweepRecord, one_sweep, sweeps
from .cells import CellSummary, cell_summaries

# how to get pandas and pyarrow, in every message that needs them
INSTALL_ANALYSIS = "pip install 'stickles[analysis]'"
STATS = ("best", "mean", "median", "worst")
TIMES = ("best_index", "eval_seconds", "host_seconds")  # the generations' other columns


def _sweep(store: Store, name: str | None) -> SweepRecord | None:
    """The sweep asked for, the file's only one, or None for a file of runs
    outside any sweep."""
    if name is None and not sweeps(store):
        return None
    return one_sweep(store, name)


def _cells(store: Store, record: SweepRecord) -> dict[str, dict[str, Any]]:
    """Every run's cell: the written one of a finished run, else its plan's."""
    cells = written_cells(store, record.sweep_id)
    if len(cells) < record.spec.n_runs:
        for plan in expand(record.spec, f"sweep {record.name}"):
            cells.setdefault(plan.run_id, plan.cell)
    return cells


def stored_runs(store: Store, record: SweepRecord | None) -> list[StoredRun]:
    """The runs of a sweep (None: every run of the file), oldest first.

    Args:
        store: An open results file (`stickles.results.store.open_store`).
        record: The sweep, or None for every run of the file.
    """
    sweep_id = None if record is None else record.sweep_id
    cells = _cells(store, record) if record is not None else {}
    table = store.generation_table(sweep_id)
    return [
        StoredRun.of(info, cells.get(info.run_id, {}), table)
        for info in store.runs(sweep_id)
    ]


def generation_rows(runs: list[StoredRun], times: bool) -> list[dict[str, Any]]:
    """One row per generation of runs: run_id, cell, seed, gen, STATS and
    best_so_far (and, if `times`, best_index, eval_seconds and
    host_seconds)."""
    out = []
    names = STATS + ("best_so_far",) + (TIMES if times else ())
    for r in runs:
        columns = {k: getattr(r, k).tolist() for k in STATS + TIMES}
        columns["best_so_far"] = np.maximum.accumulate(r.best).tolist()
        columns["best_index"] = [int(i) for i in columns["best_index"]]
        for g in range(r.generations):
            row = {"run_id": r.run_id, **r.cell, "seed": r.seed, "gen": g}
            row.update((k, columns[k][g]) for k in names)
            out.append(row)
    return out


def cell_rows(
    spec: SweepSpec, cells: list[CellSummary], names: tuple[str, ...] = RUN_STATS
) -> list[dict[str, Any]]:
    """One row per cell: its axes, seeds, and each statistic's mean and 95%
    interval (NaN where none), for the statistics `names`."""
    keys = [k for k, _ in spec.axes]
    out = []
    for c in cells:
        row: dict[str, Any] = {**c.cell} if keys else {"cell": cell_label({})}
        row.update(seeds=c.seeds, planned_seeds=c.planned)
        for name in names:
            s = c.stats[name]
            row[f"{name}_mean"] = s.mean
            row[f"{name}_ci95_low"] = np.nan if s.low is None else s.low
            row[f"{name}_ci95_high"] = np.nan if s.high is None else s.high
        if "pelvis_step_max" in names:
            row["pelvis_step_max_max"] = c.stats["pelvis_step_max"].top
        out.append(row)
    return out


def progress_of(r: StoredRun) -> dict[str, float]:
    """PROGRESS_STATS of a run from its generations written (NaN: none)."""
    if not r.generations:
        return dict.fromkeys(PROGRESS_STATS, np.nan)
    return progress_stats(r.best)


def run_rows(runs: list[StoredRun]) -> list[dict[str, Any]]:
    """One row per run (the `runs` table)."""
    out = []
    for r in runs:
        i = r.info
        row = {"run_id": i.run_id, "name": i.name, "status": i.status, **r.cell}
        row.update(seed=i.seed, engine=i.engine, precision=i.precision, host=i.host)
        row["generations"] = r.generations
        row.update(progress_of(r))
        row.update(
            kernel_seconds=i.kernel_seconds,
            host_seconds=i.host_seconds,
            created=i.created,
            updated=i.updated,
        )
        out.append(row)
    return out


def table_rows(
    db: str | Path, table: str, sweep: str | None = None
) -> list[dict[str, Any]]:
    """The rows of one of TABLES of a results file (see the module's doc).

    Args:
        db: A results file (a sweep's, or a run's run.db), or a run folder.
        table: `runs`, `generations` or `cells` (a sweep's only).
        sweep: The sweep's name, for a file holding several.

    Returns:
        One dict a row, the columns as the module's doc lists them.
    """
    if table not in TABLES:
        raise StickleError(f"unknown table {table!r}: use one of {', '.join(TABLES)}")
    with open_store(db) as store:
        record = _sweep(store, sweep)
        runs = stored_runs(store, record)
    if table == "runs":
        return run_rows(runs)
    if table == "generations":
        return generation_rows(runs, times=True)
    if record is None:
        raise StickleError(
            f"{db}: holds no sweep, so no cells (its runs and generations are "
            "exported as for any file)"
        )
    return cell_rows(record.spec, progress_cells(record, runs), PROGRESS_STATS)


def progress_cells(record: SweepRecord, runs: list[StoredRun]) -> list[CellSummary]:
    """Each cell's summary of its finished runs' PROGRESS_STATS (the gait's
    NaN: nothing is re-simulated)."""
    done = []
    for r in runs:
        if r.info.status == "done":
            values = {k: float(np.nan) for k in RUN_STATS} | progress_of(r)
            done.append(RunStats(r.run_id, r.cell, r.seed, values, np.nan))
    return cell_summaries(record.spec, done)


def _pandas():
    try:
        import pandas
    except ImportError:
        raise StickleError(f"DataFrames need pandas: {INSTALL_ANALYSIS}") from None
    return pandas


def runs(db: str | Path, sweep: str | None = None):
    """The `runs` table of a results file as a pandas DataFrame.

    Args:
        db: A results file (a sweep's, or a run's run.db), or a run folder.
        sweep: The sweep's name, for a file holding several.
    """
    return _pandas().DataFrame(table_rows(db, "runs", sweep))


def generations(db: str | Path, sweep: str | None = None):
    """The `generations` table of a results file as a pandas DataFrame.

    Args:
        db: A results file (a sweep's, or a run's run.db), or a run folder.
        sweep: The sweep's name, for a file holding several.
    """
    return _pandas().DataFrame(table_rows(db, "generations", sweep))


def cells(db: str | Path, sweep: str | None = None):
    """The `cells` table of a sweep's results file as a pandas DataFrame.

    Args:
        db: A sweep's results file.
        sweep: The sweep's name, for a file holding several.
    """
    return _pandas().DataFrame(table_rows(db, "cells", sweep))
