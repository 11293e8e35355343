"""Reading a sweep's results file: progress (`stickles sweep status`), and the
report (`stickles sweep report`): tables, figures, claims' verdicts, CSV and
Parquet files, and an index.html that shows them together.

Two measures of a run's final score are kept apart everywhere: the last
generation's best (`last_best`) and the best of all generations
(`best_so_far`); the GA keeps no elite, so the first can be below the second.
A cell's value is the mean over its finished seeds with a 95% Student t
interval. The per-run statistics are stickles.measures.runstats'; a
quality-diversity run's archive is reported per cell by
stickles.report.archives.
"""

import dataclasses
import re
from pathlib import Path
from typing import Any

from rich.console import Console

from ..claims.parse import load_claims
from ..claims.verdicts import evaluate_claims
from ..errors import StickleError
from ..figures.facets import facet_figure
from ..figures.summary import summary_figure
from ..grid import terminal_table
from ..labels import plural
from ..measures.runstats import RunStats, run_stats
from ..outputs import atomic, check_folder, make_parents
from ..results.provenance import summary as provenance_summary
from ..results.records import StoredRun
from ..results.store import Store, open_store
from ..results.sweeps import done_runs
from ..sweep.store import SweepRecord, one_sweep
from ..tomlio import parse_assignments
from .archives import (
    archive_cells,
    archive_figures,
    archive_grid,
    comparison_grid,
    family_grid,
)
from .budgets import sweep_figures
from .cells import CellSummary, cell_grid, cell_summaries, gait_grid, pivot_grids
from .export import claim_rows, write_tables
from .page import Section, write_page
from .results import INSTALL_ANALYSIS, cell_rows, generation_rows
from .views import claims_grid, claims_text

# what a report writes in its folder
REPLACED = ("*.png", "*.csv", "*.parquet", "*.html")


def _tables(
    record: SweepRecord,
    runs: list[StoredRun],
    stats: list[RunStats],
    cells: list[CellSummary],
) -> dict[str, list[dict[str, Any]]]:
    run_rows = [
        {
            "run_id": s.run_id,
            **s.cell,
            "seed": s.seed,
            **s.values,
            "resimulated_fitness": s.resim_fitness,
        }
        for s in stats
    ]
    return {
        "cells": cell_rows(record.spec, cells),
        "runs": run_rows,
        "generations": generation_rows(runs, times=False),
    }


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-")


def _figures(record, runs, cells, folder) -> list[tuple[Path, str]]:
    spec, title = record.spec, f"{record.name}: "
    curves = [(r.cell, r.best) for r in runs]
    out = []
    for measure, stem, caption in (
        (
            "best",
            "figure7-best",
            "The paper's Figure 7 per cell: the best score "
            "of each generation, mean over seeds with its 95% t band; its last "
            "point is the last generation's best.",
        ),
        (
            "best_so_far",
            "figure7-best-so-far",
            "The same for the best so far "
            "(the best of all generations up to each one).",
        ),
    ):
        path = folder / f"{stem}.png"
        with atomic(path) as tmp:
            facet_figure(spec.axes, curves, measure, title).savefig(tmp)
        out.append((path, caption))
    path = folder / "summary.png"
    with atomic(path) as tmp:
        summary_figure(spec.axes, [(c.cell, c.stats) for c in cells], title).savefig(
            tmp
        )
    out.append((path, "Final best per cell, both measures, with 95% t intervals."))
    return out


def parse_where(items: list[str]) -> dict[str, Any]:
    """`KEY=VALUE` texts (a TOML value: 4, 2.5, "rotating" or rotating) as a
    dict; a text without `=` is one error line."""
    return parse_assignments(items, "--where")


def restrict(
    record: SweepRecord, runs: list[StoredRun], where: dict[str, Any]
) -> tuple[SweepRecord, list[StoredRun]]:
    """The sub-grid where each axis `key` of `where` holds its value: that
    axis keeps only the value, and only its runs remain (e.g. one joint speed
    of an ablation, so that claims compare cells of one physics)."""
    axes = dict(record.spec.axes)
    for key, value in where.items():
        if key not in axes:
            raise StickleError(
                f"--where {key}: not an axis of sweep {record.name!r} "
                f"(axes: {', '.join(axes) or 'none'})"
            )
        if value not in axes[key]:
            raise StickleError(
                f"--where {key}={value!r}: the axis holds "
                f"{', '.join(map(repr, axes[key]))}"
            )
        axes[key] = (value,)
        runs = [r for r in runs if r.cell.get(key) == value]
    spec = dataclasses.replace(record.spec, axes=tuple(axes.items()))
    return dataclasses.replace(record, spec=spec), runs


def _first(store: Store, run_id: str) -> dict[str, Any] | None:
    """What produced a sweep's run (its first session), None if unrecorded."""
    sessions = store.provenance(run_id)
    return sessions[0][1] if sessions else None


def sweep_report(
    db: str | Path,
    out: str | Path | None = None,
    name: str | None = None,
    console: Console | None = None,
    claims: str | Path | None = None,
    device: str | None = None,
    where: dict[str, Any] | None = None,
    force: bool = False,
) -> list[Path]:
    """Print the sweep's tables (and the claims' verdicts, given a claims
    file), and write figures, cells/runs/generations(/claims).csv (and
    .parquet with pyarrow) and index.html into `out`.

    Gait statistics are re-simulated where the file holds none yet (see
    stickles.measures.runstats). The folder is checked before any work.

    Args:
        db: A sweep's results file.
        out: The report's folder (default: DB-report beside DB).
        name: The sweep's name, for a file holding several.
        console: Where the tables go (None: a new rich Console, stdout).
        claims: A claims file or shipped name (`paper`).
        device: The OpenCL device of the re-simulations.
        where: Report only the sub-grid where each axis key holds its value.
        force: Replace files of other kinds in `out` (files of the report's
            kinds are always replaced).

    Returns:
        The files written.
    """
    console = console or Console()
    db = Path(db)
    claim_file = load_claims(claims) if claims is not None else None
    folder = Path(out) if out is not None else db.parent / f"{db.stem}-report"
    check_folder(folder, "--out", REPLACED, force)
    make_parents(folder / "cells.csv")
    with open_store(db) as store:
        record = one_sweep(store, name)
        runs = done_runs(store, record.sweep_id)
        if where:
            record, runs = restrict(record, runs, where)

        def note(n: int) -> None:
            console.print(
                f"re-simulating the final best of {plural(n, 'run')} for their gait "
                "statistics",
                soft_wrap=True,
            )

        stats = run_stats(store, runs, device, note)
        provenance = provenance_summary([_first(store, r.run_id) for r in runs])
        by_evaluations = sweep_figures(store, record, runs, folder, _slug)
        archives = archive_cells(store, record.sweep_id, runs)
    spec = record.spec
    cells = cell_summaries(spec, stats)
    lead = (
        f"{record.name} ({record.sweep_id}): {len(runs)} of "
        f"{plural(spec.n_runs, 'run')} "
        "done. last best: the last generation's best score; best so far: the "
        "best of all generations (the GA keeps no elite); mean over seeds "
        "with a 95% t interval; metres travelled in +x."
    )
    console.print(lead, soft_wrap=True)
    for line in provenance:
        console.print(line, soft_wrap=True, markup=False)
    moved = [s for s in stats if s.resim_fitness != s.values["last_best"]]
    if moved:
        console.print(
            f"[yellow]warning: {len(moved)} runs' final best "
            "re-simulates to another score than stored (the physics "
            "changed since?); the gait statistics are of the "
            "re-simulation[/yellow]",
            soft_wrap=True,
        )
    grids = [cell_grid(spec, cells, "cells: mean over seeds (m in +x)")]
    pivots = {m: pivot_grids(spec, cells, m) for m in ("last_best", "best_so_far")}
    gait = gait_grid(spec, cells, "gait of the final bests (mean over seeds)")
    narrow = gait_grid(spec, cells, gait.title, wide=False)
    claim_results = (
        evaluate_claims(claim_file, spec, stats) if claim_file is not None else None
    )
    qd_grids = [archive_grid(archives), family_grid(archives)] if archives else []
    compared = comparison_grid(archives)
    qd_grids += [compared] if compared is not None else []
    for g in [*grids, *pivots["last_best"], narrow, *qd_grids]:
        console.print(terminal_table(g.dropping_fixed(), console.width, rules=False))
    tables = _tables(record, runs, stats, cells)
    sections = []
    if claim_file is not None and claim_results is not None:
        for text in claims_text(claim_results, claim_file.alpha, claim_file.path.name):
            console.print(text)
        tables["claims"] = claim_rows(claim_results)
        sections.append(
            Section(
                f"Claims ({claim_file.path.name})",
                grids=(claims_grid(claim_results, claim_file.alpha),),
            )
        )
    figures = _figures(record, runs, cells, folder) if runs else []
    qd_figures = archive_figures(archives, folder, _slug)
    files = [f for f, _ in figures + qd_figures] + by_evaluations
    data_files, parquet = write_tables(folder, tables)
    if not parquet:
        console.print(
            f"pyarrow is not installed: wrote CSV only ({INSTALL_ANALYSIS} "
            "for Parquet)",
            soft_wrap=True,
            markup=False,
        )
    sections += [
        Section("Figure 7 by cell", figures=tuple(figures[:2])),
        Section(
            "Final best per cell",
            figures=tuple(figures[2:]),
            grids=tuple(pivots["last_best"] + pivots["best_so_far"]),
        ),
        *(
            [
                Section(
                    "Best by stickle evaluations",
                    figures=tuple(
                        (
                            f,
                            "Best score against stickles evaluated, mean with one "
                            "standard deviation, per value of an axis.",
                        )
                        for f in by_evaluations
                    ),
                )
            ]
            if by_evaluations
            else []
        ),
        Section("Cells", grids=tuple(grids)),
        *(
            [
                Section(
                    "Quality-diversity archives",
                    grids=tuple(qd_grids),
                    figures=tuple(qd_figures),
                )
            ]
            if archives
            else []
        ),
        Section("Gait of each cell's final bests", gait.note, grids=(gait,)),
        Section("Provenance", "\n".join(provenance)),
    ]
    page = write_page(
        folder / "index.html", f"Sweep {record.name}", lead, sections, data_files
    )
    files += data_files + [page]
    for path in files:
        console.print(f"wrote {path}", soft_wrap=True)
    return files
