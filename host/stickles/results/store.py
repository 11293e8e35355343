"""The results store: one SQLite file (WAL, foreign keys) holding many runs.

A single `stickles evolve` writes one run into `runs/NAME/run.db`; a sweep
writes many runs into one file with the same schema (stickles.results.schema).
Every reader (show, record, plots, the report) goes through `Store` and so
reads both; every writer goes through its `writing()` (stickles.results.write).

Arrays are stored as raw little-endian float64 bytes with their shape as a
JSON list (stickles.results.values). Each generation is written in one
transaction: its statistics, its best genome, its population and scores, and
the checkpoint to resume from, or none of them. A sweep keeps each
generation's statistics and best genome but, by default, no populations
(see stickles.sweep.store).

Readers (show, record, replay, plot, sweep status and report) open a file
read-only (`mode=ro`) and change nothing in it or beside it: a writer leaves
the file in rollback-journal mode when it closes, so a reader needs no WAL
side files, and a file left in WAL mode by a killed writer without its -wal
file is opened `immutable`. Writers hold stickles.results.lock's lock.
"""

import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..errors import StickleError
from ..ranges import MAX_INT
from ..terminal import few, short_ids
from . import elites, schema
from .elites import ArchiveStep, Elites
from .records import Checkpoint, GenerationStats, RunInfo
from .values import checked_generation, from_blob, genome_blob, json_object
from .write import RunSlice, Writer

DB_NAME = "run.db"  # the store inside a run folder
# a `generations` row (of `generations g`) as GenerationStats holds it
_GENERATION = ", ".join(f"g.{c}" for c in GenerationStats.__dataclass_fields__)


class Store:
    """A results file; `Store(path)` opens it for writing, creating the schema
    if new; `Store(path, readonly=True)` opens an existing one to read only."""

    def __init__(self, path: str | Path, create: bool = True, readonly: bool = False):
        self.path = Path(path)
        self.readonly = readonly
        if (readonly or not create) and not self.path.is_file():
            raise StickleError(f"{self.path}: no such run database")
        self.db = schema.connect(self.path, readonly)

    def close(self) -> None:
        """Close; a writer first leaves the file in rollback-journal mode (no
        WAL side files for readers), unless another connection is open."""
        if not self.readonly:
            try:
                self.db.execute("PRAGMA journal_mode = DELETE")
            except sqlite3.Error:
                pass
        self.db.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """BEGIN IMMEDIATE ... COMMIT, rolled back on any exception (Ctrl-C too);
        database errors become a `StickleError` naming the file."""
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.Error as e:
            raise StickleError(f"{self.path}: {e}") from e
        try:
            yield self.db
            self.db.execute("COMMIT")
        except BaseException as e:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            if isinstance(e, sqlite3.Error):
                raise StickleError(f"{self.path}: {e}") from e
            raise

    # -- writing -------------------------------------------------------------

    @contextmanager
    def writing(self) -> Iterator[Writer]:
        """The file's writer (stickles.results.write) inside one transaction."""
        with self.transaction() as db:
            yield Writer(db, self.path)

    def sync_less(self) -> None:
        """Commit without waiting for the disk (WAL mode keeps the file whole
        if the process dies; a power cut may lose the last commits)."""
        self.db.execute("PRAGMA synchronous = NORMAL")

    def create_run(
        self,
        run_id: str,
        name: str,
        config: str,
        seed: int,
        engine: str,
        precision: str,
        sweep_id: str | None = None,
    ) -> None:
        """A new run in status 'running'; an existing run_id is refused."""
        with self.writing() as w:
            w.add_run(run_id, name, config, seed, engine, precision, sweep_id)

    def commit_generation(
        self,
        run_id: str,
        stats: GenerationStats,
        genomes: np.ndarray,
        fitness: np.ndarray,
        checkpoint: Checkpoint,
        population: bool = True,
        archive: ArchiveStep | None = None,
    ) -> None:
        """Generation `stats.gen` of a run in ONE transaction: its statistics,
        best genome, genomes (n, n_dof, ns, 2) and fitness (n,) (unless not
        `population`: a sweep's run), the checkpoint, a quality-diversity
        run's archive step (stickles.results.elites), the run's time totals.
        Writing the same generation again replaces it."""
        one = RunSlice(
            run_id,
            (stats,),
            (genomes[stats.best_index],),
            ((genomes, fitness),) if population else None,
            () if archive is None else (archive,),
            checkpoint,
        )
        with self.writing() as w:
            w.write([one])

    def record_provenance(self, run_id: str, from_gen: int, info: dict) -> None:
        """What produced a run's generations from `from_gen` on (a dict from
        stickles.results.provenance.collect); the same session recorded again is
        replaced."""
        with self.writing() as w:
            w.provenance([(run_id, from_gen, info)])

    def set_status(self, run_id: str, status: str) -> None:
        """Mark a run 'running', 'done' or 'interrupted'."""
        with self.writing() as w:
            w.set_status([run_id], status)

    # -- reading -------------------------------------------------------------

    def runs(self, sweep_id: str | None = None) -> list[RunInfo]:
        """All runs (of one sweep, if given), oldest first."""
        sql = "SELECT * FROM runs"
        args: tuple = ()
        if sweep_id is not None:
            sql, args = sql + " WHERE sweep_id = ?", (sweep_id,)
        rows = self.db.execute(sql + " ORDER BY created, rowid", args).fetchall()
        return [RunInfo(*row) for row in rows]

    def run(self, run_id: str | None = None) -> RunInfo:
        """One run by id or by a unique prefix of its id; without an id, the
        file's only run."""
        if run_id is None:
            runs = self.runs()
            if len(runs) != 1:
                raise StickleError(
                    f"{self.path}: holds {len(runs)} runs, name one with --run-id "
                    f"(a unique prefix is enough; `stickles show {self.path}` "
                    "lists them)"
                )
            return runs[0]
        row = self.db.execute(
            "SELECT * FROM runs WHERE run_id = ?", (run_id,)
        ).fetchone()
        if row is not None:
            return RunInfo(*row)
        rows = self.db.execute(
            "SELECT * FROM runs WHERE substr(run_id, 1, ?) = ? ORDER BY run_id",
            (len(run_id), run_id),
        ).fetchall()
        if len(rows) == 1:
            return RunInfo(*rows[0])
        if not rows:
            raise StickleError(
                f"{self.path}: no run {run_id!r} (`stickles show {self.path}` "
                "lists the runs)"
            )
        ids = list(short_ids(r[0] for r in rows).values())
        raise StickleError(
            f"{self.path}: run id prefix {run_id!r} is ambiguous: {len(rows)} runs "
            f"start with it ({few(ids)}); give more of it"
        )

    def generations(self, run_id: str, gen: int | None = None) -> list[GenerationStats]:
        """The finished generations of a run, in order (only `gen`, if given)."""
        sql = f"SELECT {_GENERATION} FROM generations g WHERE run_id = ?"
        args: tuple = (run_id,) if gen is None else (run_id, gen)
        rows = self.db.execute(
            sql + ("" if gen is None else " AND gen = ?") + " ORDER BY gen", args
        )
        return [checked_generation(row, f"{self.path}: run {run_id!r}") for row in rows]

    def generation_table(self, sweep_id: str | None = None) -> dict[str, np.ndarray]:
        """Every run's generations (of one sweep's runs, if given), checked,
        by run id: (G, 7), GENERATION_COLUMNS (stickles.results.records) in
        order; a run without generations is not in it."""
        sql = f"SELECT g.run_id, {_GENERATION} FROM generations g"
        args: tuple = ()
        if sweep_id is not None:
            sql += " JOIN runs r ON r.run_id = g.run_id WHERE r.sweep_id = ?"
            args = (sweep_id,)
        rows: dict[str, list] = {}
        for run_id, *row in self.db.execute(sql + " ORDER BY g.run_id, g.gen", args):
            checked_generation(row, f"{self.path}: run {run_id!r}")
            rows.setdefault(run_id, []).append(row[1:])
        return {r: np.array(v, dtype=np.float64) for r, v in rows.items()}

    def has_run(self, run_id: str) -> bool:
        """Whether the file holds a run of exactly this id."""
        row = self.db.execute(
            "SELECT 1 FROM runs WHERE run_id = ?", (run_id,)
        ).fetchone()
        return row is not None

    def provenance(self, run_id: str) -> list[tuple[int, dict]]:
        """(first generation, provenance dict) of each session of a run, in
        order; empty for a run stored before provenance was recorded."""
        rows = self.db.execute(
            "SELECT from_gen, info FROM provenance WHERE run_id = ? ORDER BY from_gen",
            (run_id,),
        ).fetchall()
        what = f"{self.path}: run {run_id!r}: its provenance from generation"
        return [(g, json_object(text, f"{what} {g}")) for g, text in rows]

    def _no_generation(self, run_id: str, gen: int) -> StickleError:
        done = len(self.generations(run_id))
        return StickleError(
            f"{self.path}: run {run_id!r} has no generation {gen} "
            f"({done} finished: 0..{done - 1})"
        )

    def _stats(self, run_id: str, gen: int) -> GenerationStats:
        found = self.generations(run_id, gen) if 0 <= gen <= MAX_INT else []
        if not found:  # (beyond an SQLite integer: none)
            raise self._no_generation(run_id, gen)
        return found[0]

    def has_populations(self, run_id: str) -> bool:
        """Whether the run's full populations are stored (a sweep's, by
        default, are not: only each generation's best genome)."""
        return (
            self.db.execute(
                "SELECT 1 FROM populations WHERE run_id = ? LIMIT 1", (run_id,)
            ).fetchone()
            is not None
        )

    def population(self, run_id: str, gen: int) -> tuple[np.ndarray, np.ndarray]:
        """Genomes (n, n_dof, ns, 2) and fitness (n,) of generation `gen`."""
        stats = self._stats(run_id, gen)
        row = self.db.execute(
            "SELECT shape, genomes, fitness FROM populations"
            " WHERE run_id = ? AND gen = ?",
            (run_id, gen),
        ).fetchone()
        if row is None:
            raise self._only_best(run_id, stats, "")
        what = f"{self.path}: run {run_id!r}, generation {gen}: its population"
        genomes = genome_blob(row[0], row[1], what, batch=True)
        fitness = from_blob([genomes.shape[0]], row[2], what + "'s fitness")
        return genomes, fitness

    def genome(self, run_id: str, gen: int, index: int) -> tuple[np.ndarray, float]:
        """Genome (n_dof, ns, 2) and stored fitness of stickle `index` of
        generation `gen`: from the population, or, where none was stored, the
        generation's best genome (the only stickle then available)."""
        stats = self._stats(run_id, gen)
        if self.has_populations(run_id):
            genomes, fitness = self.population(run_id, gen)
            if not 0 <= index < genomes.shape[0]:
                raise StickleError(
                    f"generation {gen} has stickles 0..{genomes.shape[0] - 1}, "
                    f"not {index}"
                )
            return genomes[index], float(fitness[index])
        genome = self._best_genome(run_id, gen)
        if genome is None or index != stats.best_index:
            raise self._only_best(run_id, stats, f", not stickle {index}")
        return genome, stats.best

    def _only_best(self, run_id: str, stats: GenerationStats, more: str):
        return StickleError(
            f"{self.path}: run {run_id!r} stored no populations, only the best "
            f"genome of each generation (generation {stats.gen}: stickle "
            f"{stats.best_index}){more}"
        )

    def _best_genome(self, run_id: str, gen: int) -> np.ndarray | None:
        """The stored best genome (n_dof, ns, 2) of generation `gen`, if any."""
        row = self.db.execute(
            "SELECT shape, genome FROM best_genomes WHERE run_id = ? AND gen = ?",
            (run_id, gen),
        ).fetchone()
        what = f"{self.path}: run {run_id!r}, generation {gen}: its best genome"
        return None if row is None else genome_blob(row[0], row[1], what, batch=False)

    def best_genome(self, run_id: str, gen: int) -> tuple[np.ndarray, float, int]:
        """Generation `gen`'s best stickle: genome (n_dof, ns, 2), its stored
        fitness and its index (kept for every run, with or without
        populations)."""
        stats = self._stats(run_id, gen)
        genome = self._best_genome(run_id, gen)
        if genome is None:
            genome, fitness = self.genome(run_id, gen, stats.best_index)
            return genome, fitness, stats.best_index
        return genome, stats.best, stats.best_index

    def best(self, run_id: str) -> tuple[int, int, float, np.ndarray]:
        """(gen, index, fitness, genome (n_dof, ns, 2)) of the best stickle of
        the whole run (the earliest generation wins a tie)."""
        row = self.db.execute(
            "SELECT gen, best_index, best FROM generations WHERE run_id = ?"
            " ORDER BY best DESC, gen LIMIT 1",
            (run_id,),
        ).fetchone()
        if row is None:
            raise StickleError(f"{self.path}: run {run_id!r} has no generations")
        genome, _, _ = self.best_genome(run_id, row[0])
        return row[0], row[1], row[2], genome

    def elites(self, run_id: str, n_groups: int, genome: tuple, size: int) -> Elites:
        """A quality-diversity run's archive, its cells within a grid of
        `size` (stickles.results.elites.read_elites)."""
        return elites.read_elites(self.db, self.path, run_id, n_groups, genome, size)

    def archive_stats(self, run_id: str) -> tuple[np.ndarray, ...]:
        """(gens, cells, QD scores) of a run's archive (elites.read_stats)."""
        return elites.read_stats(self.db, self.path, run_id)

    def read_bytes(self, row_bytes: int) -> int:
        """About how much memory reading every run's generations and best
        genomes takes (`row_bytes` a generation's statistics)."""
        rows = self.db.execute("SELECT count(*) FROM generations").fetchone()[0]
        genomes = self.db.execute(
            "SELECT total(length(genome)) FROM best_genomes"
        ).fetchone()[0]
        return int(rows * row_bytes + genomes)

    def checkpoint(self, run_id: str) -> Checkpoint | None:
        """The state to resume `run_id` from, or None before generation 0."""
        row = self.db.execute(
            "SELECT next_gen, shape, population, strategy_state FROM checkpoints"
            " WHERE run_id = ?",
            (run_id,),
        ).fetchone()
        if row is None:
            return None
        what = f"{self.path}: run {run_id!r}: its checkpoint"
        if isinstance(row[0], bool) or not isinstance(row[0], int) or row[0] < 0:
            raise StickleError(f"{what} resumes at generation {row[0]!r}")
        population = genome_blob(row[1], row[2], what, batch=True)
        return Checkpoint(row[0], population, json_object(row[3], what))


def store_path(path: str | Path) -> Path:
    """The results file of a run folder (runs/NAME/run.db) or a .db file."""
    path = Path(path)
    if path.is_dir():
        if not (path / DB_NAME).is_file():
            raise StickleError(f"{path}: not a run folder (it has no {DB_NAME})")
        return path / DB_NAME
    if path.is_file():
        return path
    if path.suffix == ".db":
        raise StickleError(f"{path}: no such file")
    raise StickleError(f"{path}: no such run folder or results file")


def open_store(path: str | Path, write: bool = False) -> Store:
    """The store of a run folder (runs/NAME, holding run.db) or a .db file,
    read-only unless `write` (a writer holds its stickles.results.lock first)."""
    return Store(store_path(path), create=False, readonly=not write)
