"""The results file's schema: every version's tables, and what opening a file
checks and adds.

Schema version 2 added the tables `best_genomes`, `sweeps` and `sweep_runs`,
version 3 the table `provenance` (what produced each run:
stickles.results.provenance, one row per session of a run, from the
generation it started at), version 4 the tables `elites` and
`archive_stats` (a quality-diversity run's archive: stickles.results.elites),
and version 5 named the checkpoints' JSON column for what it holds,
`strategy_state` (it was `rng`). An older file gets the newer tables (empty)
and the column's name when it is opened for writing (`upgrade`), and a
read-only open sees them as empty temporary tables and a temporary view
(`check_readable`).
"""

import os
import sqlite3
import urllib.parse
from pathlib import Path

from ..errors import StickleError
from . import elites

SCHEMA_VERSION = 5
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
    strategy_state TEXT NOT NULL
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
_UPGRADES = {1: _SCHEMA_V2 + _SCHEMA_V3 + _V4, 2: _SCHEMA_V3 + _V4, 3: _V4, 4: ""}
_UPGRADES_TEMP = {
    1: _SCHEMA_V2_TEMP + _SCHEMA_V3_TEMP + _V4_TEMP,
    2: _SCHEMA_V3_TEMP + _V4_TEMP,
    3: _V4_TEMP,
    4: "",
}
# version 5's name of the checkpoints' column: given to an older file when
# written, seen through a view when read
_RENAME_STATE = "ALTER TABLE checkpoints RENAME COLUMN rng TO strategy_state"
_STATE_VIEW = (
    "CREATE TEMP VIEW checkpoints AS SELECT run_id, next_gen, shape, population,"
    " rng AS strategy_state FROM main.checkpoints"
)


def _old_state_column(db: sqlite3.Connection) -> bool:
    """Whether `checkpoints` calls its strategy state `rng` (before version 5)."""
    columns = db.execute("PRAGMA main.table_info(checkpoints)").fetchall()
    return any(c[1] == "rng" for c in columns)


def connect(path: Path, readonly: bool) -> sqlite3.Connection:
    """A connection to the results file `path`, its schema checked: read-only
    (`check_readable`: nothing written), or for writing (`upgrade`, foreign
    keys on, WAL mode); a file that is not one is one StickleError."""
    db: sqlite3.Connection | None = None
    try:
        if readonly:
            db = _connect_readonly(path)
            check_readable(db, path)
        else:
            db = sqlite3.connect(path, isolation_level=None)
            db.execute("PRAGMA foreign_keys = ON")
            db.execute("BEGIN IMMEDIATE")
            upgrade(db, path)
            db.execute("COMMIT")
            db.execute("PRAGMA journal_mode = WAL")
        return db
    except BaseException as e:
        if db is not None:
            db.close()
        if not isinstance(e, sqlite3.DatabaseError):
            raise
        if isinstance(e, sqlite3.OperationalError):  # a full disk, say
            raise StickleError(f"{path}: cannot open it ({e})") from None
        raise StickleError(f"{path}: not a stickles run database ({e})") from None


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


def _version(db: sqlite3.Connection) -> int | None:
    """The file's schema version; None for a new, empty file."""
    version = db.execute("PRAGMA user_version").fetchone()[0]
    tables = db.execute(
        "SELECT count(*) FROM sqlite_master WHERE type = 'table'"
    ).fetchone()[0]
    return None if version == 0 and not tables else version


def _refused(path: Path, version: int) -> StickleError:
    return StickleError(
        f"{path}: not a stickles run database of schema version "
        f"{SCHEMA_VERSION} (its user_version is {version})"
    )


def check_readable(db: sqlite3.Connection, path: Path) -> None:
    """Refuse an empty, foreign or newer file without writing to it; give an
    older one the newer tables, empty and temporary, and the newer column
    name through a temporary view."""
    version = _version(db)
    if version is None:
        raise StickleError(f"{path}: an empty file, not a stickles run database")
    if version in _UPGRADES_TEMP:
        _execute_script(db, _UPGRADES_TEMP[version])
        if _old_state_column(db):
            db.execute(_STATE_VIEW)
    elif version != SCHEMA_VERSION:
        raise _refused(path, version)


def upgrade(db: sqlite3.Connection, path: Path) -> None:
    """Inside the caller's transaction: create the schema in a new file, add
    the newer versions' tables and column name to an older one; refuse a
    foreign or newer one."""
    version = _version(db)
    if version == SCHEMA_VERSION:
        return
    if version is None:
        _execute_script(db, _SCHEMA + _UPGRADES[1])
    elif version in _UPGRADES:
        _execute_script(db, _UPGRADES[version])
        if _old_state_column(db):
            db.execute(_RENAME_STATE)
    else:
        raise _refused(path, version)
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
