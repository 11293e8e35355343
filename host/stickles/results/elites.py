"""A quality-diversity run's archive in the results file: its elites, cell by
cell, and its size and QD score after every generation (schema version 4,
stickles.results.schema).

    elites         (run_id, cell): the generation that found the cell's
                   elite, its distance, its contact shares (len(GROUPS),)
                   float64 and its genome (n_dof, ns, 2) float64
    archive_stats  (run_id, gen): cells filled and QD score after generation
                   gen

A generation writes the cells it filled or improved (`ArchiveStep`) in the
transaction that writes the generation, so the file's archive is always the
one of its last generation; both tables hang off `generations`, so the rows
of a generation that a sweep drops go with it. Cells are pyribs's flat
indices of a (x_bins, y_bins) grid: cell = ix * y_bins + iy.
"""

import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import StickleError
from .values import f8_bytes, from_blob

SCHEMA = """
CREATE TABLE elites (
    run_id TEXT NOT NULL,
    cell INTEGER NOT NULL,
    gen INTEGER NOT NULL,
    distance REAL NOT NULL,
    shares BLOB NOT NULL,
    shape TEXT NOT NULL,
    genome BLOB NOT NULL,
    PRIMARY KEY (run_id, cell),
    FOREIGN KEY (run_id, gen) REFERENCES generations (run_id, gen)
        ON DELETE CASCADE
);
CREATE TABLE archive_stats (
    run_id TEXT NOT NULL,
    gen INTEGER NOT NULL,
    cells INTEGER NOT NULL,
    qd_score REAL NOT NULL,
    PRIMARY KEY (run_id, gen),
    FOREIGN KEY (run_id, gen) REFERENCES generations (run_id, gen)
        ON DELETE CASCADE
);
"""
# the same tables, empty, for a read-only open of an older file
SCHEMA_TEMP = """
CREATE TEMP TABLE elites (run_id TEXT, cell INTEGER, gen INTEGER, distance REAL,
    shares BLOB, shape TEXT, genome BLOB);
CREATE TEMP TABLE archive_stats (run_id TEXT, gen INTEGER, cells INTEGER,
    qd_score REAL);
"""


@dataclass(frozen=True)
class Elites:
    """k cells of an archive: cells (k,) int64 flat cell indices, gens (k,)
    int64 the generation each was found in, distances (k,) float64, shares
    (k, n_groups) float64 every limb group's contact share, genomes (k,
    n_dof, ns, 2) float64."""

    cells: np.ndarray
    gens: np.ndarray
    distances: np.ndarray
    shares: np.ndarray
    genomes: np.ndarray

    @classmethod
    def empty(cls, n_dof: int, ns: int, n_groups: int) -> "Elites":
        return cls(
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros(0),
            np.zeros((0, n_groups)),
            np.zeros((0, n_dof, ns, 2)),
        )

    def __len__(self) -> int:
        return len(self.cells)

    def where(self, keep: np.ndarray) -> "Elites":
        """The elites where the bool (k,) mask `keep` holds."""
        return Elites(
            self.cells[keep],
            self.gens[keep],
            self.distances[keep],
            self.shares[keep],
            self.genomes[keep],
        )


@dataclass(frozen=True)
class ArchiveStep:
    """What one generation did to an archive: the elites it found (cells it
    filled or improved), and the archive's cells and QD score after it."""

    found: Elites
    cells: int
    qd_score: float


def write_step(db: sqlite3.Connection, run_id: str, gen: int, step: ArchiveStep):
    """Generation `gen`'s archive step, inside the caller's transaction."""
    f = step.found
    db.executemany(
        "INSERT INTO elites (run_id, cell, gen, distance, shares, shape, genome)"
        " VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT (run_id, cell) DO UPDATE SET"
        " gen = excluded.gen, distance = excluded.distance,"
        " shares = excluded.shares, shape = excluded.shape,"
        " genome = excluded.genome",
        [
            (
                run_id,
                int(c),
                int(g),
                float(d),
                f8_bytes(s),
                json.dumps(list(x.shape)),
                f8_bytes(x),
            )
            for c, g, d, s, x in zip(
                f.cells, f.gens, f.distances, f.shares, f.genomes, strict=True
            )
        ],
    )
    db.execute(
        "INSERT INTO archive_stats (run_id, gen, cells, qd_score) VALUES (?, ?, ?, ?)"
        " ON CONFLICT (run_id, gen) DO UPDATE SET cells = excluded.cells,"
        " qd_score = excluded.qd_score",
        (run_id, gen, step.cells, step.qd_score),
    )


def read_elites(
    db: sqlite3.Connection,
    path: Path,
    run_id: str,
    n_groups: int,
    genome: tuple,
    size: int,
) -> Elites:
    """A run's archive (its last generation's), by cell; every value checked
    (genome: the run's (n_dof, ns, 2); size: its grid's cells, which every
    cell lies within)."""
    rows = db.execute(
        "SELECT cell, gen, distance, shares, shape, genome FROM elites"
        " WHERE run_id = ? ORDER BY cell",
        (run_id,),
    ).fetchall()
    out = Elites.empty(genome[0], genome[1], n_groups)
    if not rows:
        return out
    cells, gens, dist, shares, genomes = [], [], [], [], []
    for cell, gen, d, s, shape, g in rows:
        what = f"{path}: run {run_id!r}: its archive's cell {cell!r}"
        if not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0
            for v in (cell, gen)
        ):
            raise StickleError(f"{what} has cell or generation {gen!r}, not >= 0")
        if cell >= size:
            raise StickleError(
                f"{what} lies beyond the run's grid of {size} cells (the file is "
                "damaged)"
            )
        if isinstance(d, bool) or not isinstance(d, int | float) or not np.isfinite(d):
            raise StickleError(f"{what} has distance {d!r}, not a finite number")
        if shape != json.dumps(list(genome)):
            raise StickleError(f"{what} has genome shape {shape!r}, not {genome}")
        cells.append(cell)
        gens.append(gen)
        dist.append(float(d))
        shares.append(from_blob([n_groups], s, f"{what}: its shares"))
        genomes.append(from_blob(list(genome), g, f"{what}: its genome"))
    return Elites(
        np.array(cells, np.int64),
        np.array(gens, np.int64),
        np.array(dist),
        np.stack(shares),
        np.stack(genomes),
    )


def read_stats(
    db: sqlite3.Connection, path: Path, run_id: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gens, cells, QD scores), each (G,), of every generation of a run's
    archive, in order (empty for a run of another strategy)."""
    rows = db.execute(
        "SELECT gen, cells, qd_score FROM archive_stats WHERE run_id = ? ORDER BY gen",
        (run_id,),
    ).fetchall()
    for gen, cells, score in rows:
        if (
            any(
                isinstance(v, bool) or not isinstance(v, int) or v < 0
                for v in (gen, cells)
            )
            or isinstance(score, bool)
            or not isinstance(score, int | float)
            or not np.isfinite(score)
        ):
            raise StickleError(
                f"{path}: run {run_id!r}: its archive after generation {gen!r} "
                f"holds {cells!r} cells of QD score {score!r} (the file is damaged)"
            )
    a = np.array(rows, dtype=np.float64).reshape(len(rows), 3)
    return a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2]
