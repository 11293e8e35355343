"""A sweep's quality-diversity runs in its report: per grid cell, the
archives' coverage and QD score over seeds, the gait families they found and
the best distance of each, the archive heatmap of all seeds merged, QD score
and coverage by evaluations, and the strategies compared seed by seed.

Coverage is the share of the grid's cells filled, the QD score the sum of
the elites' forward distances (stickles.strategies.qd), each after the run's
last generation, as a mean over seeds with a 95% t interval. A family's best
is the furthest elite of the family in any seed's archive, "k/n" the seeds
whose archive holds one; each seed's best of a family is also averaged over
the seeds holding one. Two strategies are compared where their cells
differ in the strategy alone, seed by seed (the same seed draws the same
generation 0): the mean difference with its 95% t interval, and the seeds in
which the second is at least the first.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..config import Setup
from ..figures.archive import archive_figure, progress_figure, save
from ..grid import Grid, text_columns
from ..labels import cell_label
from ..measures import atlas
from ..results.elites import Elites
from ..results.store import Store
from ..results.sweeps import run_configs
from ..stats import interval
from ..strategies.options import QD
from .cells import fmt_interval


@dataclass(frozen=True)
class ArchiveCell:
    """A grid cell's quality-diversity runs: seeds (runs,), final coverage
    and QD score (runs,), their progress (evaluations (G,), coverage and QD
    score (runs, G)), and the archive of all seeds merged."""

    cell: dict
    qd: QD
    world: str
    strategy: str
    seeds: np.ndarray
    coverage: np.ndarray
    score: np.ndarray
    spent: np.ndarray
    coverage_curves: np.ndarray
    score_curves: np.ndarray
    merged: Elites
    found: dict[str, int]  # family: seeds whose archive holds one
    seed_bests: dict[str, np.ndarray]  # family: (runs,) each seed's best, NaN
    # where its archive holds none

    @property
    def label(self) -> str:
        return cell_label(self.cell)


def archive_cells(store: Store, sweep_id: str, runs: Sequence) -> list[ArchiveCell]:
    """The quality-diversity cells of a sweep's runs (each with run_id, cell
    and seed: stickles.results.records.StoredRun), in the order of their runs."""
    configs = run_configs(store, sweep_id)
    by_cell: dict[str, list[tuple[Any, Setup]]] = {}
    for r in runs:
        setup = Setup.from_json(configs[r.run_id], f"{store.path}: run {r.run_id}")
        if atlas.is_qd(setup):
            by_cell.setdefault(cell_label(r.cell), []).append((r, setup))
    out = []
    for group in by_cell.values():
        archives, curves, found = [], [], dict.fromkeys(atlas.FAMILIES, 0)
        bests: dict[str, list[float]] = {f: [] for f in atlas.FAMILIES}
        for r, setup in group:
            elites = atlas.run_archive(store, r.run_id, setup)
            archives.append(elites)
            curves.append(atlas.run_progress(store, r.run_id, setup))
            for name, best in atlas.family_bests(elites).items():
                found[name] += best is not None
                bests[name].append(np.nan if best is None else best.distance)
        lengths = {len(c[0]) for c in curves}
        if len(lengths) != 1 or 0 in lengths:
            continue  # runs of one cell share a budget; a damaged file may not,
            # and an older file's runs hold no archive's progress
        setup = group[0][1]
        coverage = np.stack([c[1] for c in curves])
        score = np.stack([c[2] for c in curves])
        out.append(
            ArchiveCell(
                group[0][0].cell,
                setup.experiment.qd,
                setup.world.name,
                setup.experiment.strategy,
                np.array([r.seed for r, _ in group]),
                coverage[:, -1],
                score[:, -1],
                curves[0][0],
                coverage,
                score,
                atlas.merged(archives),
                found,
                {f: np.array(v) for f, v in bests.items()},
            )
        )
    return out


def archive_grid(cells: list[ArchiveCell]) -> Grid:
    """Coverage, QD score and each family's best, a row per cell."""
    rows = []
    for c in cells:
        bests = atlas.family_bests(c.merged)
        n = len(c.seeds)
        rows.append(
            [
                c.label,
                str(n),
                fmt_interval(interval(c.coverage.tolist()), 100.0),
                fmt_interval(interval(c.score.tolist())),
            ]
            + [
                "-" if b is None else f"{b.distance:.2f} ({c.found[f]}/{n})"
                for f, b in bests.items()
            ]
        )
    return Grid(
        text_columns(["cell", "seeds", "coverage %", "QD score", *atlas.FAMILIES]),
        rows,
        "archives: coverage (% of cells), QD score (m), each gait family's best "
        "distance (m) over the seeds' archives (seeds holding one)",
        note="mean over seeds with a 95% t interval; families: stickles.measures.atlas",
    )


def family_grid(cells: list[ArchiveCell]) -> Grid:
    """Each family's best distance per seed, over the seeds holding one."""
    rows = [
        [c.label]
        + [
            "-"
            if not c.found[f]
            else f"{fmt_interval(interval(c.seed_bests[f].tolist()))} ({c.found[f]})"
            for f in atlas.FAMILIES
        ]
        for c in cells
    ]
    return Grid(
        text_columns(["cell", *atlas.FAMILIES]),
        rows,
        "each seed's best distance (m) of each gait family: mean over the seeds "
        "whose archive holds one (their number)",
        note="mean with a 95% t interval",
    )


def _pairs(cells: list[ArchiveCell]) -> list[tuple[ArchiveCell, ArchiveCell]]:
    """Cells that differ in their strategy alone, in order of appearance."""
    out = []
    for i, a in enumerate(cells):
        for b in cells[i + 1 :]:
            rest_a = {k: v for k, v in a.cell.items() if k != "strategy"}
            rest_b = {k: v for k, v in b.cell.items() if k != "strategy"}
            if a.strategy != b.strategy and rest_a == rest_b:
                out.append((a, b))
    return out


def comparison_grid(cells: list[ArchiveCell]) -> Grid | None:
    """The second strategy of each pair of cells against the first, seed by
    seed: coverage and QD score differences; None without pairs."""
    rows = []
    for a, b in _pairs(cells):
        common = np.intersect1d(a.seeds, b.seeds)
        ia = [int(np.flatnonzero(a.seeds == s)[0]) for s in common]
        ib = [int(np.flatnonzero(b.seeds == s)[0]) for s in common]
        rest = cell_label({k: v for k, v in a.cell.items() if k != "strategy"})
        row = [rest, f"{b.strategy} - {a.strategy}", str(len(common))]
        pairs = ((a.coverage, b.coverage, 100.0), (a.score, b.score, 1.0))
        for va, vb, scale in pairs:
            d = vb[ib] - va[ia]
            at_least = f"{int((d >= 0).sum())}/{len(d)}"
            row += [fmt_interval(interval(d.tolist()), scale), at_least]
        rows.append(row)
    if not rows:
        return None
    return Grid(
        text_columns(
            [
                "cell",
                "difference",
                "seeds",
                "coverage (points)",
                "at least",
                "QD score (m)",
                "at least",
            ],
            keys=2,
        ),
        rows,
        "strategies compared at equal evaluations, seed by seed",
        note="mean difference over the seeds both ran, with a 95% t interval; "
        "'at least': seeds in which the second is at least the first",
    )


def heatmap(c: ArchiveCell) -> Figure:
    """A cell's merged archive as a heatmap, its families' best marked."""
    return archive_figure(
        atlas.grid(c.merged, c.qd),
        (c.qd.x_min, c.qd.x_max),
        (c.qd.y_min, c.qd.y_max),
        c.qd.descriptors,
        atlas.marks(c.merged, c.qd),
        f"{c.strategy}, {c.world}: {len(c.merged)} of {c.qd.cells} cells "
        f"({len(c.seeds)} seeds)",
    )


def short_labels(cells: list[ArchiveCell]) -> list[str]:
    """Each cell's values of the axes whose values differ between the cells
    (`strategy=cma-me, world=rotating` -> `cma-me, rotating`)."""
    if not cells:
        return []
    keys = [k for k in cells[0].cell if len({str(c.cell.get(k)) for c in cells}) > 1]
    return [", ".join(str(c.cell[k]) for k in keys) or c.label for c in cells]


def progress(cells: list[ArchiveCell]) -> Figure:
    """Every cell's coverage and QD score by evaluations."""
    return progress_figure(
        [
            (label, c.spent, c.coverage_curves, c.score_curves)
            for label, c in zip(short_labels(cells), cells, strict=True)
        ]
    )


def archive_figures(
    cells: list[ArchiveCell], folder: Path, slug
) -> list[tuple[Path, str]]:
    """A merged heatmap per cell and the QD progress of every cell."""
    out = []
    for c in cells:
        path = save(heatmap(c), folder / f"archive-{slug(c.label)}.png")
        out.append(
            (
                path,
                f"{c.label}: the archives of every seed merged, "
                "each cell's best distance; marks: each gait family's "
                "best",
            )
        )
    if cells:
        path = save(progress(cells), folder / "qd-by-evaluations.png")
        out.append(
            (
                path,
                "Coverage and QD score by stickle evaluations, mean over "
                "seeds, min-max shaded.",
            )
        )
    return out
