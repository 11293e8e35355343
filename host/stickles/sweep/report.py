"""Reading a sweep's results file: progress (`stickles sweep status`), and the
per-cell table, per-axis plots (against evaluations too, for sweeps of
strategies or budgets) and CSV/Parquet export (`stickles sweep report`).

A run's final best is the best score of its last generation. A cell's row
gives its mean over the finished seeds with a 95% Student t interval (see
stats.py), and the first generation at which the mean over seeds of the best
score reached half its final value.
"""

import csv
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from rich.console import Console
from rich.table import Table

from ..store import Store, open_store
from ..strategies.figures import sweep_figures
from .spec import cell_label
from .stats import half_generation, mean_interval
from .store import SweepRecord, one_sweep, sweeps

STATS = ("best", "mean", "median", "worst")


@dataclass(frozen=True)
class DoneRun:
    """A finished run of a sweep: its cell, seed and (G, 4) statistics
    (best, mean, median, worst of each generation)."""

    run_id: str
    cell: dict[str, Any]
    seed: int
    stats: np.ndarray


def done_runs(store: Store, sweep_id: str) -> list[DoneRun]:
    """The sweep's finished runs, in the order they were written."""
    rows = store.db.execute(
        "SELECT r.run_id, s.cell, r.seed FROM runs r JOIN sweep_runs s"
        " ON r.run_id = s.run_id WHERE s.sweep_id = ? AND r.status = 'done'"
        " ORDER BY s.rowid",
        (sweep_id,),
    ).fetchall()
    gens: dict[str, list[tuple[float, ...]]] = {r[0]: [] for r in rows}
    for run_id, *values in store.db.execute(
        "SELECT g.run_id, g.best, g.mean, g.median, g.worst FROM generations g"
        " JOIN sweep_runs s ON g.run_id = s.run_id WHERE s.sweep_id = ?"
        " ORDER BY g.run_id, g.gen",
        (sweep_id,),
    ):
        if run_id in gens:
            gens[run_id].append(tuple(values))
    return [
        DoneRun(r, json.loads(c), s, np.array(gens[r], dtype=np.float64))
        for r, c, s in rows
    ]


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def sweep_status(db: str | Path, console: Console) -> None:
    """Runs done, running, left and the time left, for every sweep in `db`.

    The pace is a shard's wall time over its runs, averaged over the finished
    runs; the ETA divides the runs left by it and by the number of workers
    that finished runs."""
    with open_store(db) as store:
        found = sweeps(store)
        if not found:
            console.print(f"{store.path}: holds no sweep", soft_wrap=True)
        for sw in found:
            counts = dict(
                store.db.execute(
                    "SELECT status, count(*) FROM runs WHERE sweep_id = ?"
                    " GROUP BY status",
                    (sw.sweep_id,),
                ).fetchall()
            )
            done, running = counts.get("done", 0), counts.get("running", 0)
            left = sw.spec.n_runs - done - running
            console.print(
                f"[bold]{sw.name}[/bold] ({sw.sweep_id}): {sw.spec.n_runs} runs: "
                f"{done} done, {running} running, {left} left "
                f"({counts.get('interrupted', 0)} of them interrupted)",
                soft_wrap=True,
            )
            pace, workers, kernel, host, last = store.db.execute(
                "SELECT avg(s.wall_seconds), count(DISTINCT s.worker),"
                " total(r.kernel_seconds), total(r.host_seconds), max(s.finished)"
                " FROM sweep_runs s JOIN runs r ON r.run_id = s.run_id"
                " WHERE s.sweep_id = ?",
                (sw.sweep_id,),
            ).fetchone()
            if not done:
                continue
            todo = left + running
            eta = "done" if not todo else f"ETA {_duration(todo * pace / workers)}"
            console.print(
                f"  {pace:.2f} s a run on each of {workers} worker"
                f"{'s' if workers != 1 else ''}: {eta}; finished runs' time: "
                f"eval {kernel:.1f} s, host {host:.1f} s; last finished {last}",
                soft_wrap=True,
            )


@dataclass(frozen=True)
class CellRow:
    """A grid cell's summary over its finished seeds."""

    cell: dict[str, Any]
    seeds: int
    planned: int
    final_mean: float | None
    low: float | None
    high: float | None
    half_gen: int | None


def _mean_curve(curves: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation by generation of curves of any lengths
    (a generation's statistics over the curves that reach it)."""
    width = max(len(c) for c in curves)
    grid = np.full((len(curves), width), np.nan)
    for i, c in enumerate(curves):
        grid[i, : len(c)] = c
    counts = np.sum(~np.isnan(grid), axis=0)
    mean = np.nansum(grid, axis=0) / counts
    dev = np.where(counts > 1, np.nanstd(grid, axis=0, ddof=0), 0.0)
    return mean, dev


def cell_rows(record: SweepRecord, runs: list[DoneRun]) -> list[CellRow]:
    """One row per grid cell, in grid order."""
    by_cell: dict[str, list[DoneRun]] = {}
    for r in runs:
        by_cell.setdefault(json.dumps(r.cell), []).append(r)
    rows = []
    for cell in record.spec.cells():
        mine = by_cell.get(json.dumps(cell), [])
        if not mine:
            rows.append(
                CellRow(cell, 0, len(record.spec.seeds), None, None, None, None)
            )
            continue
        mean, low, high = mean_interval([r.stats[-1, 0] for r in mine])
        curve, _ = _mean_curve([r.stats[:, 0] for r in mine])
        rows.append(
            CellRow(
                cell,
                len(mine),
                len(record.spec.seeds),
                mean,
                low,
                high,
                half_generation(curve),
            )
        )
    return rows


def _fmt(x: float | None, digits: int = 4) -> str:
    return "" if x is None else f"{x:.{digits}f}"


def _table(record: SweepRecord, rows: list[CellRow]) -> Table:
    table = Table(
        title=f"{record.name}: final best (m in +x), mean over seeds "
        "with its 95% t-interval"
    )
    keys = [k for k, _ in record.spec.axes]
    for k in keys:
        table.add_column(k)
    for col in ("seeds", "final best", "95% interval", "half at gen"):
        table.add_column(col, justify="right")
    for r in rows:
        interval = "" if r.low is None else f"{r.low:.4f} .. {r.high:.4f}"
        table.add_row(
            *(str(r.cell[k]) for k in keys),
            f"{r.seeds}/{r.planned}",
            _fmt(r.final_mean),
            interval,
            "" if r.half_gen is None else str(r.half_gen),
        )
    return table


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-")


def plot_axis(
    runs: list[DoneRun], key: str | None, values: Sequence[Any], path: Path, title: str
) -> Path:
    """Best by generation, one line per value of axis `key` (all runs for
    None): the mean over its runs, shaded one standard deviation each side."""
    fig = Figure(figsize=(6.4, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for value in values:
        mine = [r.stats[:, 0] for r in runs if key is None or r.cell[key] == value]
        if not mine:
            continue
        mean, dev = _mean_curve(mine)
        gens = np.arange(len(mean))
        label = "all runs" if key is None else f"{key.split('.')[-1]} = {value}"
        (line,) = ax.plot(
            gens, mean, marker="o", markersize=3, label=f"{label} ({len(mine)} runs)"
        )
        ax.fill_between(
            gens, mean - dev, mean + dev, color=line.get_color(), alpha=0.2, linewidth=0
        )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("best distance in +x (m), mean ± sd")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    fig.savefig(path)
    return path


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else [])
        writer.writeheader()
        writer.writerows(rows)
    return path


def _parquet():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        return None
    return pyarrow


def sweep_report(
    db: str | Path,
    out: str | Path | None = None,
    name: str | None = None,
    console: Console | None = None,
) -> list[Path]:
    """The cell table (printed), a best-by-generation plot per axis, and
    cells.csv and generations.csv (and .parquet, if pyarrow is importable)
    in `out` (default: DB's folder / DB-NAME-report). Returns the files."""
    console = console or Console()
    db = Path(db)
    with open_store(db) as store:
        record = one_sweep(store, name)
        runs = done_runs(store, record.sweep_id)
    folder = Path(out) if out is not None else db.parent / f"{db.stem}-report"
    folder.mkdir(parents=True, exist_ok=True)
    keys = [k for k, _ in record.spec.axes]
    rows = cell_rows(record, runs)
    console.print(
        f"{record.name} ({record.sweep_id}): {len(runs)} of "
        f"{record.spec.n_runs} runs done",
        soft_wrap=True,
    )
    console.print(_table(record, rows))
    files = []
    if runs:
        axes = record.spec.axes or ((None, (None,)),)
        for key, values in axes:
            path = folder / f"best-by-{_slug(key) if key else 'generation'}.png"
            title = f"{record.name}: best by generation" + (
                f", by {key}" if key else ""
            )
            files.append(plot_axis(runs, key, values, path, title))
        with open_store(db) as store:
            files.extend(sweep_figures(store, record, runs, folder, _slug))
    cells = [
        {
            **r.cell,
            "seeds": r.seeds,
            "planned_seeds": r.planned,
            "final_best_mean": r.final_mean,
            "ci95_low": r.low,
            "ci95_high": r.high,
            "half_gen": r.half_gen,
        }
        for r in rows
    ]
    gens = [
        {
            "run_id": r.run_id,
            **r.cell,
            "seed": r.seed,
            "gen": g,
            **dict(zip(STATS, (float(x) for x in r.stats[g]), strict=True)),
        }
        for r in runs
        for g in range(len(r.stats))
    ]
    if not keys:
        cells = [{"cell": cell_label({}), **c} for c in cells]
    tables = {"cells": cells, "generations": gens}
    for stem, table in tables.items():
        files.append(_write_csv(folder / f"{stem}.csv", table))
    pyarrow = _parquet()
    if pyarrow is None:
        console.print(
            "pyarrow is not installed: wrote CSV only (pip install "
            "pyarrow for Parquet)",
            soft_wrap=True,
        )
    else:
        for stem, table in tables.items():
            path = folder / f"{stem}.parquet"
            pyarrow.parquet.write_table(pyarrow.Table.from_pylist(table), path)
            files.append(path)
    for path in files:
        console.print(f"wrote {path}", soft_wrap=True)
    return files
