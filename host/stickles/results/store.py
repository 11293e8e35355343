"""The results store: one SQLite file (WAL, foreign keys) holding many runs.

A single `stickles evolve` writes one run into `runs/NAME/run.db`; a sweep
writes many runs into one file with the same schema. Every reader (show,
record, plots) goes through `Store` and so reads both.

Arrays are stored as raw little-endian float64 bytes with their shape as a
JSON list. Each generation is written in one transaction: its statistics, its
best genome, its population and scores, and the checkpoint to resume from, or
none of them. A sweep keeps each generation's statistics and best genome but,
by default, no populations (see stickles.sweep.store).

Schema version 2 added the tables `best_genomes`, `sweeps` and `sweep_runs`,
version 3 the table `provenance` (what produced each run: stickles.results.provenance,
one row per session of a run, from the generation it started at), version 4
the tables `elites` and `archive_stats` (a quality-diversity run's archive:
stickles.results.elites). An older
file gets the newer tables (empty) when it is opened for writing, and a
read-only open sees them as empty temporary tables.

Readers (show, record, replay, plot, sweep status and report) open a file
read-only (`mode=ro`) and change nothing in it or beside it: a writer leaves
the file in rollback-journal mode when it closes, so a reader needs no WAL
side files, and a file left in WAL mode by a killed writer without its -wal
file is opened `immutable`. Writers hold stickles.results.lock's lock.
"""

import json
import os
import socket
import sqlite3
import urllib.parse
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..errors import StickleError
from ..terminal import few, short_ids
from . import elites
from .blobs import from_blob, genome_blob, to_blob
from .elites import ArchiveStep, Elites

SCHEMA_VERSION = 4
DB_NAME = "run.db"  # the store inside a run folder
STATUSES = ("running", "done", "interrupted")

_SCHEMA = """
CREATE TABLE runs (
    run_id TEXT PRIMARY KEY,
    sweep_id TEXT,
    name TEXT NOT NULL,
    config TEXT NOT NULL,
    seed INTEGER NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('running', 'done', 'interrupted')),
    created TEXT NOT NULL,
    updated TEXT NOT NULL,
    host TEXT NOT NULL,
    engine TEXT NOT NULL,
    precision TEXT NOT NULL,
    kernel_seconds REAL NOT NULL DEFAULT 0,
    host_seconds REAL NOT NULL DEFAULT 0
);
CREATE INDEX runs_by_sweep ON runs (sweep_id);
CREATE TABLE generations (
    run_id TEXT NOT NULL REFERENCES runs (run_id) ON DELETE CASCADE,
    gen INTEGER NOT NULL,
    best REAL NOT NULL,
    mean REAL NOT NULL,
    median REAL NOT NULL,
    worst REAL NOT NULL,
    best_index INTEGER NOT NULL,
    eval_seconds REAL NOT NULL,
    host_seconds REAL NOT NULL,
    PRIMARY KEY (run_id, gen)
);
CREATE TABLE populations (
    run_id TEXT NOT NULL,
    gen INTEGER NOT NULL,
    shape TEXT NOT NULL,
    genomes BLOB NOT NULL,
    fitness BLOB NOT NULL,
    PRIMARY KEY (run_id, gen),
    FOREIGN KEY (run_id, gen) REFERENCES generations (run_id, gen)
        ON DELETE CASCADE
);
CREATE TABLE checkpoints (
    run_id TEXT PRIMARY KEY REFERENCES runs (run_id) ON DELETE CASCADE,
    next_gen INTEGER NOT NULL,
    shape TEXT NOT NULL,
    population BLOB NOT NULL,
    rng TEXT NOT NULL
);
"""

_SCHEMA_V2 = """
CREATE TABLE best_genomes (
    run_id TEXT NOT NULL,
    gen INTEGER NOT NULL,
    shape TEXT NOT NULL,
    genome BLOB NOT NULL,
    PRIMARY KEY (run_id, gen),
    FOREIGN KEY (run_id, gen) REFERENCES generations (run_id, gen)
        ON DELETE CASCADE
);
CREATE TABLE sweeps (
    sweep_id TEXT PRIMARY KEY,
    name TEXT NOT NULL,
    spec TEXT NOT NULL,
    created TEXT NOT NULL
);
CREATE TABLE sweep_runs (
    run_id TEXT PRIMARY KEY REFERENCES runs (run_id) ON DELETE CASCADE,
    sweep_id TEXT NOT NULL REFERENCES sweeps (sweep_id),
    cell TEXT NOT NULL,
    worker TEXT NOT NULL,
    device TEXT NOT NULL,
    shard_id TEXT NOT NULL,
    shard_runs INTEGER NOT NULL,
    wall_seconds REAL NOT NULL,
    finished TEXT NOT NULL
);
CREATE INDEX sweep_runs_by_sweep ON sweep_runs (sweep_id);
"""

_SCHEMA_V3 = """
CREATE TABLE provenance (
    run_id TEXT NOT NULL REFERENCES runs (run_id) ON DELETE CASCADE,
    from_gen INTEGER NOT NULL,
    info TEXT NOT NULL,
    PRIMARY KEY (run_id, from_gen)
);
"""

# the newer versions' tables, empty, for a read-only open of an older file
_SCHEMA_V3_TEMP = """
CREATE TEMP TABLE provenance (run_id TEXT, from_gen INTEGER, info TEXT);
"""
_SCHEMA_V2_TEMP = """
CREATE TEMP TABLE best_genomes (run_id TEXT, gen INTEGER, shape TEXT, genome BLOB);
CREATE TEMP TABLE sweeps (sweep_id TEXT, name TEXT, spec TEXT, created TEXT);
CREATE TEMP TABLE sweep_runs (run_id TEXT, sweep_id TEXT, cell TEXT, worker TEXT,
    device TEXT, shard_id TEXT, shard_runs INTEGER, wall_seconds REAL,
    finished TEXT);
"""


# what brings a file of version N to SCHEMA_VERSION (for writing; read-only)
_V4, _V4_TEMP = elites.SCHEMA, elites.SCHEMA_TEMP
_UPGRADES = {1: _SCHEMA_V2 + _SCHEMA_V3 + _V4, 2: _SCHEMA_V3 + _V4, 3: _V4}
_UPGRADES_TEMP = {
    1: _SCHEMA_V2_TEMP + _SCHEMA_V3_TEMP + _V4_TEMP,
    2: _SCHEMA_V3_TEMP + _V4_TEMP,
    3: _V4_TEMP,
}


def _connect_readonly(path: Path) -> sqlite3.Connection:
    """A read-only connection that creates no file: `mode=ro`, and
    `immutable` for a WAL-mode file without its -wal file (no writer is
    active then, and a read-only folder could not take the -shm file)."""
    if not os.access(path, os.R_OK):
        raise StickleError(f"{path}: cannot read it (permission denied)")
    with open(path, "rb") as f:
        head = f.read(20)
    uri = f"file:{urllib.parse.quote(str(path.absolute()))}?mode=ro"
    wal = len(head) == 20 and head[18] == 2
    if wal and not Path(f"{path}-wal").exists():
        uri += "&immutable=1"
    return sqlite3.connect(uri, uri=True, isolation_level=None)


def _execute_script(db: sqlite3.Connection, script: str) -> None:
    """Each statement of `script` inside the caller's transaction."""
    for statement in script.split(";"):
        if statement.strip():
            db.execute(statement)


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def json_object(text: str, what: str) -> dict:
    """Stored JSON text that must be an object; else one StickleError naming
    `what` (the file, the run and the field)."""
    try:
        data = json.loads(text)
    except (TypeError, ValueError, RecursionError) as e:
        raise StickleError(f"{what} is not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise StickleError(f"{what} is not a JSON object")
    return data


def finite_rows(rows: Sequence[Sequence], what: str) -> np.ndarray:
    """Stored numbers (rows, columns) as float64, each a finite number (not a
    text or a blob); else one StickleError naming `what` and the row."""
    for i, row in enumerate(rows):
        for v in row:
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not (np.isfinite(v))
            ):
                raise StickleError(
                    f"{what}: generation {i} holds {v!r} where a finite number belongs"
                )
    return np.array(rows, dtype=np.float64).reshape(len(rows), -1)


@dataclass(frozen=True)
class RunInfo:
    """One row of `runs`; config is the resolved configuration's JSON text."""

    run_id: str
    sweep_id: str | None
    name: str
    config: str
    seed: int
    status: str
    created: str
    updated: str
    host: str
    engine: str
    precision: str
    kernel_seconds: float
    host_seconds: float


@dataclass(frozen=True)
class GenerationStats:
    """One row of `generations`: the scores of generation `gen` summarised."""

    gen: int
    best: float
    mean: float
    median: float
    worst: float
    best_index: int
    eval_seconds: float
    host_seconds: float

    @classmethod
    def of(
        cls, gen: int, fitness: np.ndarray, eval_seconds: float, host_seconds: float
    ) -> "GenerationStats":
        """Statistics of fitness (population,); best_index: first maximum."""
        f = np.asarray(fitness, dtype=np.float64)
        return cls.many(gen, f[None], [eval_seconds], [host_seconds])[0]

    @classmethod
    def many(
        cls,
        gen: int,
        fitness: np.ndarray,
        eval_seconds: Sequence[float],
        host_seconds: Sequence[float],
    ) -> list["GenerationStats"]:
        """`of` of every row of fitness (runs, population), each reduced over
        its own row as `of` reduces a lone population."""
        f = np.asarray(fitness, dtype=np.float64)
        s = np.sort(f, axis=1)  # the median as np.median gives it, without its
        n = f.shape[1]  # overhead
        median = (s[:, (n - 1) // 2] + s[:, n // 2]) / 2.0
        columns = zip(
            f.max(axis=1).tolist(),
            f.mean(axis=1).tolist(),
            median.tolist(),
            f.min(axis=1).tolist(),
            np.argmax(f, axis=1).tolist(),
            eval_seconds,
            host_seconds,
            strict=True,
        )
        return [
            cls(gen, best, mean, med, worst, index, float(e), float(h))
            for best, mean, med, worst, index, e, h in columns
        ]


# a logger's hook, called with (run id, generation, its statistics) once a
# generation is in the store (stickles.evolve, stickles.sweep.driver)
OnGeneration = Callable[[str, int, GenerationStats], None]


@dataclass(frozen=True)
class Checkpoint:
    """What resumes a run: the population (n, n_dof, ns, 2) of `next_gen`, not
    yet evaluated, and the generator state (JSON-able dict) after breeding it."""

    next_gen: int
    population: np.ndarray
    rng: dict


class Store:
    """A results file; `Store(path)` opens it for writing, creating the schema
    if new; `Store(path, readonly=True)` opens an existing one to read only."""

    def __init__(self, path: str | Path, create: bool = True, readonly: bool = False):
        self.path = Path(path)
        self.readonly = readonly
        if (readonly or not create) and not self.path.is_file():
            raise StickleError(f"{self.path}: no such run database")
        db: sqlite3.Connection | None = None
        try:
            if readonly:
                self.db = db = _connect_readonly(self.path)
                self._check_schema_readonly()
            else:
                self.db = db = sqlite3.connect(self.path, isolation_level=None)
                db.execute("PRAGMA foreign_keys = ON")
                self._check_schema()
                db.execute("PRAGMA journal_mode = WAL")
        except (sqlite3.DatabaseError, StickleError) as e:
            if db is not None:
                db.close()
            cause = e.__cause__ if isinstance(e, StickleError) else e
            if not isinstance(cause, sqlite3.DatabaseError):
                raise
            if isinstance(cause, sqlite3.OperationalError):  # a full disk, say
                raise StickleError(f"{self.path}: cannot open it ({cause})") from None
            raise StickleError(
                f"{self.path}: not a stickles run database ({cause})"
            ) from None
        except BaseException:
            if db is not None:
                db.close()
            raise

    def _check_schema_readonly(self) -> None:
        """Refuse an empty, foreign or newer file without writing to it."""
        version = self.db.execute("PRAGMA user_version").fetchone()[0]
        tables = self.db.execute(
            "SELECT count(*) FROM sqlite_master WHERE type = 'table'"
        ).fetchone()[0]
        if version == 0 and not tables:
            raise StickleError(
                f"{self.path}: an empty file, not a stickles run database"
            )
        if version in _UPGRADES_TEMP:
            _execute_script(self.db, _UPGRADES_TEMP[version])
        elif version != SCHEMA_VERSION:
            raise StickleError(
                f"{self.path}: not a stickles run database of schema version "
                f"{SCHEMA_VERSION} (its user_version is {version})"
            )

    def _check_schema(self) -> None:
        """Create the schema in a new file, add the newer versions' tables to
        an older one; refuse a foreign or newer one."""
        with self.transaction() as db:
            version = db.execute("PRAGMA user_version").fetchone()[0]
            tables = db.execute(
                "SELECT count(*) FROM sqlite_master WHERE type = 'table'"
            ).fetchone()[0]
            if version == 0 and not tables:
                _execute_script(db, _SCHEMA + _UPGRADES[1])
                db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            elif version in _UPGRADES:
                _execute_script(db, _UPGRADES[version])
                db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            elif version != SCHEMA_VERSION:
                raise StickleError(
                    f"{self.path}: not a stickles run database of schema version "
                    f"{SCHEMA_VERSION} (its user_version is {version})"
                )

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
        stamp = now()
        try:
            with self.transaction() as db:
                db.execute(
                    "INSERT INTO runs (run_id, sweep_id, name, config, seed, status,"
                    " created, updated, host, engine, precision)"
                    " VALUES (?, ?, ?, ?, ?, 'running', ?, ?, ?, ?, ?)",
                    (
                        run_id,
                        sweep_id,
                        name,
                        config,
                        seed,
                        stamp,
                        stamp,
                        socket.gethostname(),
                        engine,
                        precision,
                    ),
                )
        except StickleError as e:
            if isinstance(e.__cause__, sqlite3.IntegrityError):
                raise StickleError(
                    f"{self.path}: run {run_id!r} already exists"
                ) from None
            raise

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
        b_shape, b_blob = to_blob(genomes[stats.best_index])
        c_shape, c_blob = to_blob(checkpoint.population)
        rng = json.dumps(checkpoint.rng)
        s = stats
        with self.transaction() as db:
            db.execute(
                "INSERT INTO generations (run_id, gen, best, mean, median, worst,"
                " best_index, eval_seconds, host_seconds)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)"
                " ON CONFLICT (run_id, gen) DO UPDATE SET best = excluded.best,"
                " mean = excluded.mean, median = excluded.median,"
                " worst = excluded.worst, best_index = excluded.best_index,"
                " eval_seconds = excluded.eval_seconds,"
                " host_seconds = excluded.host_seconds",
                (
                    run_id,
                    s.gen,
                    s.best,
                    s.mean,
                    s.median,
                    s.worst,
                    s.best_index,
                    s.eval_seconds,
                    s.host_seconds,
                ),
            )
            if population:
                shape, g_blob = to_blob(genomes)
                db.execute(
                    "INSERT INTO populations (run_id, gen, shape, genomes, fitness)"
                    " VALUES (?, ?, ?, ?, ?) ON CONFLICT (run_id, gen) DO UPDATE SET"
                    " shape = excluded.shape, genomes = excluded.genomes,"
                    " fitness = excluded.fitness",
                    (run_id, s.gen, shape, g_blob, to_blob(fitness)[1]),
                )
            db.execute(
                "INSERT INTO best_genomes (run_id, gen, shape, genome)"
                " VALUES (?, ?, ?, ?) ON CONFLICT (run_id, gen) DO UPDATE SET"
                " shape = excluded.shape, genome = excluded.genome",
                (run_id, s.gen, b_shape, b_blob),
            )
            db.execute(
                "INSERT INTO checkpoints (run_id, next_gen, shape, population, rng)"
                " VALUES (?, ?, ?, ?, ?) ON CONFLICT (run_id) DO UPDATE SET"
                " next_gen = excluded.next_gen, shape = excluded.shape,"
                " population = excluded.population, rng = excluded.rng",
                (run_id, checkpoint.next_gen, c_shape, c_blob, rng),
            )
            if archive is not None:
                elites.write_step(db, run_id, s.gen, archive)
            db.execute(
                "UPDATE runs SET updated = ?,"
                " kernel_seconds = (SELECT total(eval_seconds) FROM generations"
                "  WHERE run_id = ?),"
                " host_seconds = (SELECT total(host_seconds) FROM generations"
                "  WHERE run_id = ?) WHERE run_id = ?",
                (now(), run_id, run_id, run_id),
            )

    def record_provenance(self, run_id: str, from_gen: int, info: dict) -> None:
        """What produced a run's generations from `from_gen` on (a dict from
        stickles.results.provenance.collect); the same session recorded again is
        replaced."""
        with self.transaction() as db:
            db.execute(
                "INSERT INTO provenance (run_id, from_gen, info) VALUES (?, ?, ?)"
                " ON CONFLICT (run_id, from_gen) DO UPDATE SET info = excluded.info",
                (run_id, from_gen, json.dumps(info, sort_keys=True)),
            )

    def set_status(self, run_id: str, status: str) -> None:
        """Mark a run 'running', 'done' or 'interrupted'."""
        if status not in STATUSES:
            raise StickleError(f"unknown run status {status!r}")
        with self.transaction() as db:
            db.execute(
                "UPDATE runs SET status = ?, updated = ? WHERE run_id = ?",
                (status, now(), run_id),
            )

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

    def generations(self, run_id: str) -> list[GenerationStats]:
        """The finished generations of a run, in order."""
        rows = self.db.execute(
            "SELECT gen, best, mean, median, worst, best_index, eval_seconds,"
            " host_seconds FROM generations WHERE run_id = ? ORDER BY gen",
            (run_id,),
        ).fetchall()
        return [self._checked_stats(run_id, row) for row in rows]

    def _checked_stats(self, run_id: str, row: tuple) -> GenerationStats:
        """A `generations` row, checked: integers where they belong, finite
        numbers for the scores and times."""
        gen, index = row[0], row[5]
        for name, v in zip(GenerationStats.__dataclass_fields__, row, strict=True):
            whole = name in ("gen", "best_index")
            kind = int if whole else int | float
            if (
                isinstance(v, bool)
                or not isinstance(v, kind)
                or (not whole and not np.isfinite(v))
            ):
                raise StickleError(
                    f"{self.path}: run {run_id!r}, generation {gen!r}: its "
                    f"{name} is {v!r}, not a {'whole' if whole else 'finite'} "
                    "number (the file is damaged)"
                )
        if index < 0:
            raise StickleError(
                f"{self.path}: run {run_id!r}, generation {gen}: its best_index "
                f"is {index} (the file is damaged)"
            )
        return GenerationStats(*row)

    def generation_rows(self) -> Iterator[tuple]:
        """Every generation of the file, by run id then generation: (run_id,
        best, mean, median, worst, best_index, eval_seconds, host_seconds)."""
        return self.db.execute(
            "SELECT run_id, best, mean, median, worst, best_index, eval_seconds,"
            " host_seconds FROM generations ORDER BY run_id, gen"
        )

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
        out = []
        for from_gen, text in rows:
            try:
                info = json.loads(text)
            except (TypeError, ValueError):
                info = None
            if not isinstance(info, dict):
                raise StickleError(
                    f"{self.path}: run {run_id!r}: its provenance from generation "
                    f"{from_gen} is not a JSON object"
                )
            out.append((from_gen, info))
        return out

    def _no_generation(self, run_id: str, gen: int) -> StickleError:
        done = len(self.generations(run_id))
        return StickleError(
            f"{self.path}: run {run_id!r} has no generation {gen} "
            f"({done} finished: 0..{done - 1})"
        )

    def _stats(self, run_id: str, gen: int) -> GenerationStats:
        if not 0 <= gen < 2**63:  # beyond an SQLite integer
            raise self._no_generation(run_id, gen)
        row = self.db.execute(
            "SELECT gen, best, mean, median, worst, best_index, eval_seconds,"
            " host_seconds FROM generations WHERE run_id = ? AND gen = ?",
            (run_id, gen),
        ).fetchone()
        if row is None:
            raise self._no_generation(run_id, gen)
        return self._checked_stats(run_id, row)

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
        self._stats(run_id, gen)
        row = self.db.execute(
            "SELECT shape, genomes, fitness FROM populations"
            " WHERE run_id = ? AND gen = ?",
            (run_id, gen),
        ).fetchone()
        if row is None:
            stats = self._stats(run_id, gen)
            raise StickleError(
                f"{self.path}: run {run_id!r} stored no populations, only the best "
                f"genome of each generation (generation {gen}: stickle "
                f"{stats.best_index})"
            )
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
        row = self.db.execute(
            "SELECT shape, genome FROM best_genomes WHERE run_id = ? AND gen = ?",
            (run_id, gen),
        ).fetchone()
        if row is None or index != stats.best_index:
            raise StickleError(
                f"{self.path}: run {run_id!r} stored no populations, only the best "
                f"genome of each generation (generation {gen}: stickle "
                f"{stats.best_index}), not stickle {index}"
            )
        genome = genome_blob(row[0], row[1], self._best_what(run_id, gen), False)
        return genome, stats.best

    def _best_what(self, run_id: str, gen: int) -> str:
        return f"{self.path}: run {run_id!r}, generation {gen}: its best genome"

    def best_genome(self, run_id: str, gen: int) -> tuple[np.ndarray, float, int]:
        """Generation `gen`'s best stickle: genome (n_dof, ns, 2), its stored
        fitness and its index (kept for every run, with or without
        populations)."""
        stats = self._stats(run_id, gen)
        row = self.db.execute(
            "SELECT shape, genome FROM best_genomes WHERE run_id = ? AND gen = ?",
            (run_id, gen),
        ).fetchone()
        if row is None:
            genome, fitness = self.genome(run_id, gen, stats.best_index)
            return genome, fitness, stats.best_index
        genome = genome_blob(row[0], row[1], self._best_what(run_id, gen), False)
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

    def elites(self, run_id: str, n_groups: int, genome: tuple) -> Elites:
        """A quality-diversity run's archive (stickles.results.elites.read_elites)."""
        return elites.read_elites(self.db, self.path, run_id, n_groups, genome)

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
            "SELECT next_gen, shape, population, rng FROM checkpoints WHERE run_id = ?",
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
