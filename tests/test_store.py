"""The results store: schema, many runs per file, all-or-nothing generations."""

import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from stickles.errors import StickleError
from stickles.results.records import Checkpoint, GenerationStats
from stickles.results.schema import SCHEMA_VERSION
from stickles.results.store import Store, open_store
from stickles.results.values import from_blob, to_blob

DATA = Path(__file__).parent / "data"

RNG = {
    "bit_generator": "PCG64",
    "state": {"state": 2**100 + 1, "inc": 7},
    "has_uint32": 0,
    "uinteger": 0,
}


def population(seed: int, n: int = 8) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, size=(n, 18, 3, 2)), rng.normal(size=n)


def commit(store: Store, run_id: str, gen: int, eval_seconds: float = 1.0):
    genomes, fitness = population(gen)
    stats = GenerationStats.of(gen, fitness, eval_seconds, 0.5)
    cp = Checkpoint(gen + 1, population(gen + 100)[0], {**RNG, "uinteger": gen})
    store.commit_generation(run_id, stats, genomes, fitness, cp)
    return genomes, fitness


@pytest.fixture
def store(tmp_path):
    with Store(tmp_path / "run.db") as s:
        s.create_run("r1", "first", '{"a": 1}', 3, "numpy", "float64")
        yield s


def test_a_new_file_gets_the_schema_wal_and_foreign_keys(store):
    db = store.db
    tables = {
        r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
    }
    assert tables == {
        "runs",
        "generations",
        "populations",
        "checkpoints",
        "best_genomes",
        "sweeps",
        "sweep_runs",
        "provenance",
        "elites",
        "archive_stats",
    }
    assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert db.execute("PRAGMA foreign_keys").fetchone()[0] == 1


def test_blobs_are_little_endian_float64_with_their_shape():
    a = np.arange(6, dtype=np.float32).reshape(2, 3) / 3
    shape, blob = to_blob(a)
    assert shape == "[2, 3]"
    assert blob == a.astype("<f8").tobytes()
    back = from_blob(shape, blob)
    assert back.dtype == np.float64 and (back == a.astype(np.float64)).all()
    back[0, 0] = 5.0  # a writable copy


def test_a_generation_reads_back_bit_for_bit(store):
    genomes, fitness = commit(store, "r1", 0)
    g, f = store.population("r1", 0)
    assert g.tobytes() == genomes.tobytes() and f.tobytes() == fitness.tobytes()
    [stats] = store.generations("r1")
    assert stats == GenerationStats.of(0, fitness, 1.0, 0.5)
    assert stats.best == fitness.max() and stats.best_index == fitness.argmax()
    cp = store.checkpoint("r1")
    assert cp.next_gen == 1 and cp.strategy_state == RNG
    assert (cp.population == population(100)[0]).all()


def test_generations_accumulate_and_totals_follow(store):
    for gen in range(3):
        commit(store, "r1", gen, eval_seconds=gen + 1.0)
    info = store.run("r1")
    assert info.kernel_seconds == 6.0 and info.host_seconds == 1.5
    assert [g.gen for g in store.generations("r1")] == [0, 1, 2]
    assert store.checkpoint("r1").next_gen == 3
    gen, index, best, genome = store.best("r1")
    bests = [population(g)[1].max() for g in range(3)]
    assert gen == int(np.argmax(bests)) and best == max(bests)
    assert (genome == population(gen)[0][index]).all()


def test_writing_a_generation_again_is_idempotent(store):
    commit(store, "r1", 0)
    commit(store, "r1", 0)
    assert len(store.generations("r1")) == 1
    assert store.db.execute("SELECT count(*) FROM populations").fetchone()[0] == 1
    assert store.run("r1").kernel_seconds == 1.0


def test_a_failed_generation_leaves_nothing_behind(store):
    commit(store, "r1", 0)
    store.db.execute(
        "CREATE TRIGGER fail BEFORE INSERT ON checkpoints WHEN 0 = 0"
        " BEGIN SELECT RAISE(ABORT, 'disk full'); END"
    )
    store.db.execute(
        "CREATE TRIGGER fail2 BEFORE UPDATE ON checkpoints"
        " BEGIN SELECT RAISE(ABORT, 'disk full'); END"
    )
    with pytest.raises(StickleError, match="disk full"):
        commit(store, "r1", 1)
    assert [g.gen for g in store.generations("r1")] == [0]
    assert store.db.execute("SELECT count(*) FROM populations").fetchone()[0] == 1
    assert store.checkpoint("r1").next_gen == 1
    assert store.run("r1").kernel_seconds == 1.0


class InterruptAfter:
    """A connection that raises KeyboardInterrupt once, after `n` statements."""

    def __init__(self, db: sqlite3.Connection, n: int):
        self.db, self.n = db, n

    def execute(self, *args):
        self.n -= 1
        if self.n == -1:
            raise KeyboardInterrupt
        return self.db.execute(*args)

    def executemany(self, *args):
        self.n -= 1
        if self.n == -1:
            raise KeyboardInterrupt
        return self.db.executemany(*args)

    @property
    def in_transaction(self) -> bool:
        return self.db.in_transaction


@pytest.mark.parametrize("statements", range(1, 8))
def test_ctrl_c_inside_a_generation_rolls_it_back(store, statements):
    commit(store, "r1", 0)
    real = store.db
    store.db = InterruptAfter(real, statements)  # BEGIN, 6 writes, COMMIT
    with pytest.raises(KeyboardInterrupt):
        commit(store, "r1", 1)
    store.db = real
    assert not real.in_transaction
    assert [g.gen for g in store.generations("r1")] == [0]
    assert real.execute("SELECT count(*) FROM populations").fetchone()[0] == 1
    assert store.checkpoint("r1").next_gen == 1


def test_one_file_holds_many_runs_of_many_sweeps(tmp_path):
    with Store(tmp_path / "sweep.db") as s:
        for i in range(6):
            s.create_run(
                f"run{i}",
                f"n{i}",
                "{}",
                i,
                "numpy",
                "float32",
                sweep_id="a" if i < 4 else "b",
            )
            commit(s, f"run{i}", 0)
        assert [r.run_id for r in s.runs(sweep_id="a")] == [f"run{i}" for i in range(4)]
        assert len(s.runs()) == 6
        with pytest.raises(StickleError, match="holds 6 runs"):
            s.run()
        assert s.run("run5").sweep_id == "b"
        with pytest.raises(StickleError, match="already exists"):
            s.create_run("run5", "again", "{}", 0, "numpy", "float32")


def test_a_run_id_prefix_names_a_run_when_it_is_unique(tmp_path):
    with Store(tmp_path / "many.db") as s:
        for rid in ("a1b2c3d4e5", "a1b2ffff00", "a1b2ff1234", "9999"):
            s.create_run(rid, rid, "{}", 0, "numpy", "float32")
        assert s.run("a1b2c").run_id == "a1b2c3d4e5"
        assert s.run("9999").run_id == "9999"
        assert s.run("a1b2ff1").run_id == "a1b2ff1234"
        with pytest.raises(
            StickleError,
            match=r"prefix 'a1b2f' is ambiguous: 2 "
            r"runs start with it \(a1b2ff12, a1b2ffff\)",
        ):
            s.run("a1b2f")
        with pytest.raises(StickleError, match="no run 'A1B2'"):
            s.run("A1B2")
        for rid in range(10):
            s.create_run(f"ffff{rid:04d}aa", "n", "{}", 0, "numpy", "float32")
        with pytest.raises(StickleError, match=r"\.\.\. \(6 more\)") as e:
            s.run("ffff")
        assert len(str(e.value).replace(str(s.path), "")) < 150  # a few ids only
        with pytest.raises(StickleError, match="stickles show") as e:
            s.run()
        assert "a1b2" not in str(e.value)


def test_statuses_and_foreign_keys(store):
    store.set_status("r1", "interrupted")
    assert store.run("r1").status == "interrupted"
    with pytest.raises(StickleError, match="unknown run status"):
        store.set_status("r1", "paused")
    with pytest.raises(StickleError, match="FOREIGN KEY"):
        commit(store, "no-such-run", 0)


def test_reading_what_is_not_there_fails_clearly(store, tmp_path):
    assert store.checkpoint("r1") is None
    with pytest.raises(StickleError, match="no generation 4"):
        store.population("r1", 4)
    with pytest.raises(StickleError, match="no run 'r9'"):
        store.run("r9")
    with pytest.raises(StickleError, match="no such run folder"):
        open_store(tmp_path / "nothing")
    with pytest.raises(StickleError, match=r"nothing\.db: no such file$"):
        open_store(tmp_path / "nothing.db")
    with pytest.raises(StickleError, match="not a run folder"):
        open_store(tmp_path / "..")
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(StickleError, match="not a stickles run database"):
        Store(junk)
    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.commit()
    with pytest.raises(StickleError, match="not a stickles run database"):
        Store(other)


def test_a_version_1_file_gets_the_new_tables_and_stays_readable(tmp_path):
    path = tmp_path / "old.db"
    with Store(path) as s:
        s.create_run("r1", "old", "{}", 1, "numpy", "float64")
        genomes, _ = commit(s, "r1", 0)
        for table in (
            "sweep_runs",
            "sweeps",
            "best_genomes",
            "provenance",
            "elites",
            "archive_stats",
        ):
            s.db.execute(f"DROP TABLE {table}")
        s.db.execute("PRAGMA user_version = 1")
    before = path.read_bytes()
    with open_store(path) as s:  # a reader: the file stays as it is
        assert s.db.execute("PRAGMA user_version").fetchone()[0] == 1
        assert s.run().name == "old" and s.runs(sweep_id="x") == []
        assert s.provenance("r1") == []
        gen, index, _, genome = s.best("r1")
        assert (genome == genomes[index]).all()  # from the population
    assert path.read_bytes() == before
    with open_store(path, write=True) as s:  # a writer upgrades it
        assert s.db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert s.run().name == "old"
        s.record_provenance("r1", 0, {"stickles": "x"})
        assert s.provenance("r1") == [(0, {"stickles": "x"})]


def test_without_populations_only_the_best_genome_is_there(store):
    genomes, fitness = commit(store, "r1", 0)
    store.db.execute("DELETE FROM populations")
    best = int(np.argmax(fitness))
    genome, f = store.genome("r1", 0, best)
    assert (genome == genomes[best]).all() and f == fitness.max()
    assert (store.best("r1")[3] == genomes[best]).all()
    other = (best + 1) % len(fitness)
    with pytest.raises(StickleError, match=f"only the best genome.*stickle {best}"):
        store.genome("r1", 0, other)
    with pytest.raises(StickleError, match="stored no populations"):
        store.population("r1", 0)
    with pytest.raises(StickleError, match="no generation 3"):
        store.genome("r1", 3, 0)


def test_an_older_files_checkpoint_reads_alike_before_and_after_its_upgrade(
    tmp_path,
):
    """A file before schema version 5 calls a checkpoint's strategy state
    `rng`: a reader sees it under its new name and writes nothing; a writer
    renames the column, and the checkpoint reads back the same."""
    path = tmp_path / "old.db"
    shutil.copy(DATA / "pre-accel-limit" / "numpy.db", path)
    before = path.read_bytes()
    with open_store(path) as s:
        assert s.db.execute("PRAGMA user_version").fetchone()[0] == 2
        cp = s.checkpoint(s.run().run_id)
    assert path.read_bytes() == before
    assert cp.next_gen == 2 and "bit_generator" in cp.strategy_state
    with open_store(path, write=True) as s:
        columns = [c[1] for c in s.db.execute("PRAGMA table_info(checkpoints)")]
        assert columns[-1] == "strategy_state" and "rng" not in columns
        again = s.checkpoint(s.run().run_id)
    assert again.strategy_state == cp.strategy_state and again.next_gen == 2
    assert again.population.tobytes() == cp.population.tobytes()
