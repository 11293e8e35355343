"""A results file is data, never code: a crafted checkpoint runs nothing,
damaged rows are one `error:` line each with the rest still readable, and
the writer lock never writes through a link or over a file it did not make."""

import base64
import dataclasses
import hashlib
import json
import os
import pickle
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import cma
import pytest
from helpers import one_error, quiet, run_cli

from stickles.benchmark.verify import DEFAULT_NS, SHIPPED_BODIES, SHIPPED_WORLDS
from stickles.claims.parse import load_claims
from stickles.config import load_experiment
from stickles.errors import StickleError
from stickles.evolve import evolve
from stickles.results.store import open_store

HOST = Path(__file__).resolve().parent.parent / "host"
SMALL = {
    "ga.initial_population": 8,
    "ga.top_k": 2,
    "cma_es.population": 8,
    "openai_es.population": 8,
}


def setup_of(strategy: str, generations: int = 4):
    setup = load_experiment(
        None,
        {
            "engine": "numpy",
            "strategy": strategy,
            "seed": 3,
            "generations": generations,
            "controller.ns": 2,
            **SMALL,
        },
    )
    return dataclasses.replace(setup, world=setup.world.with_frames(12))


def stop_after(gen: int):
    def stop(run_id, generation, stats):
        if generation == gen:
            raise KeyboardInterrupt

    return stop


def interrupted(folder: Path, strategy: str) -> Path:
    """A run folder of `strategy` stopped after generation 1 of 4."""
    with pytest.raises(KeyboardInterrupt):
        evolve(setup_of(strategy), folder, quiet(), on_generation=stop_after(1))
    return folder


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def set_checkpoint(db: Path, rng: dict) -> None:
    with sqlite3.connect(db) as c:
        c.execute("UPDATE checkpoints SET strategy_state = ?", (json.dumps(rng),))


def checkpoint_json(db: Path) -> dict:
    with sqlite3.connect(db) as c:
        return json.loads(
            c.execute("SELECT strategy_state FROM checkpoints").fetchone()[0]
        )


class Plant:
    """Unpickled, this creates the file `path` (any code could run there)."""

    def __init__(self, path: Path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def crafted(marker: Path) -> dict:
    """An older stickles' CMA-ES checkpoint (format 1, a pickle), crafted."""
    blob = base64.b64encode(pickle.dumps(Plant(marker))).decode()
    return {"strategy": "cma-es", "format": 1, "cma": cma.__version__, "pickle": blob}


def contents(folder: Path):
    with open_store(folder) as store:
        info = store.run()
        gens = store.generations(info.run_id)
        return (
            info.status,
            [(g.gen, g.best, g.mean, g.median, g.worst, g.best_index) for g in gens],
            [store.population(info.run_id, g.gen)[0].tobytes() for g in gens],
        )


# -- no code from data -----------------------------------------------------


def test_a_crafted_pickle_checkpoint_runs_nothing(tmp_path):
    cut = interrupted(tmp_path / "cut", "cma-es")
    db, marker = cut / "run.db", tmp_path / "planted"
    set_checkpoint(db, crafted(marker))
    before = sha(db)
    done = subprocess.run(
        [sys.executable, "-m", "stickles", "evolve", "--resume", str(cut)],
        capture_output=True,
        text=True,
    )
    assert not marker.exists(), "the checkpoint's pickle was loaded"
    one_error(
        done.returncode,
        done.stderr,
        "pickle",
        "can run any code",
        "not loaded",
        "--rebuild-state",
    )
    assert sha(db) == before


def test_a_pickled_checkpoint_is_rebuilt_from_the_stored_scores(tmp_path, capsys):
    whole = evolve(setup_of("cma-es"), tmp_path / "whole", quiet())
    cut = interrupted(tmp_path / "cut", "cma-es")
    marker = tmp_path / "planted"
    set_checkpoint(cut / "run.db", crafted(marker))
    code, _, err = run_cli(capsys, "evolve", "--resume", cut, "--rebuild-state")
    assert code == 0, err
    assert not marker.exists()
    assert contents(cut) == contents(whole)
    assert checkpoint_json(cut / "run.db") == checkpoint_json(whole / "run.db")


def test_a_cma_checkpoint_is_plain_numbers_and_resumes_to_the_same_bits(
    tmp_path, capsys
):
    whole = evolve(setup_of("cma-es"), tmp_path / "whole", quiet())
    cut = interrupted(tmp_path / "cut", "cma-es")
    rng = checkpoint_json(cut / "run.db")
    assert sorted(rng) == ["cma", "format", "seed", "strategy", "told"]
    assert (rng["format"], rng["seed"], rng["told"]["shape"]) == (2, 3, [2, 8])
    code, _, err = run_cli(capsys, "evolve", "--resume", cut)
    assert code == 0, err
    assert contents(cut) == contents(whole)


def test_no_module_unpickles_or_evaluates_stored_text():
    banned = re.compile(
        r"^\s*(import|from)\s+(pickle|marshal|shelve|dill|cloudpickle)\b"
        r"|\b(pickle|marshal)\.loads?\(|(?<![.\w])(eval|exec)\(",
        re.M,
    )
    found = [
        f"{p.relative_to(HOST)}: {m.group(0).strip()}"
        for p in sorted(HOST.rglob("*.py"))
        for m in banned.finditer(p.read_text())
    ]
    assert found == []


@pytest.mark.parametrize(
    "damage, needle",
    [
        (lambda r: {**r, "told": {**r["told"], "shape": [1, 8]}}, "'told' has shape"),
        (lambda r: {**r, "told": "many"}, "'told' is not an array"),
        (lambda r: {**r, "seed": -1}, "'seed' must be an integer"),
        (lambda r: {**r, "seed": 4}, "does not give the stored population"),
        (lambda r: {**r, "told": {**r["told"], "f8": "@@@"}}, "not base64"),
        (lambda r: {**r, "format": 7}, "format 7"),
        (lambda r: [1, 2], "not a JSON object"),
    ],
)
def test_a_damaged_cma_checkpoint_is_one_line(tmp_path, capsys, damage, needle):
    cut = interrupted(tmp_path / "cut", "cma-es")
    set_checkpoint(cut / "run.db", damage(checkpoint_json(cut / "run.db")))
    code, _, err = run_cli(capsys, "evolve", "--resume", cut)
    one_error(code, err, str(cut / "run.db"), "run ", needle)


@pytest.mark.parametrize(
    "damage, needle",
    [
        (lambda r: {**r, "mean": {**r["mean"], "shape": [3]}}, "'mean' has shape"),
        (lambda r: {**r, "step": "x"}, "'step' must be an integer"),
        (lambda r: {**r, "rng": {"bit_generator": "seed"}}, "bit generator 'seed'"),
        (lambda r: {**r, "rng": {**r["rng"], "state": 5}}, "generator state"),
    ],
)
def test_a_damaged_openai_es_checkpoint_is_one_line(tmp_path, capsys, damage, needle):
    cut = interrupted(tmp_path / "cut", "openai-es")
    rng = checkpoint_json(cut / "run.db")
    if needle == "'mean' has shape":  # a short mean: 3 numbers, as stored
        rng["mean"]["f8"] = base64.b64encode(bytes(24)).decode()
    set_checkpoint(cut / "run.db", damage(rng))
    code, _, err = run_cli(capsys, "evolve", "--resume", cut)
    one_error(code, err, str(cut / "run.db"), needle)


# -- damaged results files -------------------------------------------------


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A file holding two finished runs (populations kept)."""
    folder = tmp_path_factory.mktemp("two")
    db = folder / "two.db"
    for seed in (0, 1):
        run = evolve(setup_of("paper", 2), folder / f"r{seed}", quiet())
        with sqlite3.connect(db) as c:
            c.execute("ATTACH ? AS src", (str(run / "run.db"),))
            if seed == 0:
                for (sql,) in c.execute(
                    "SELECT sql FROM src.sqlite_master WHERE type = 'table'"
                ).fetchall():
                    c.execute(sql)
                c.execute("PRAGMA user_version = 2")
            for (t,) in c.execute(
                "SELECT name FROM src.sqlite_master WHERE type = 'table'"
            ).fetchall():
                c.execute(f"INSERT INTO {t} SELECT * FROM src.{t}")
        # the attached file is closed with the connection
    with sqlite3.connect(db) as c:
        ids = [r[0] for r in c.execute("SELECT run_id FROM runs ORDER BY rowid")]
    return db, ids


DAMAGE = {
    "config-not-json": (
        "UPDATE runs SET config = '{not json' WHERE run_id = ?",
        "its configuration is not valid JSON",
    ),
    "score-not-a-number": (
        "UPDATE generations SET best = 'abc' WHERE run_id = ? AND gen = 1",
        "its best is 'abc'",
    ),
    "score-infinite": (
        "UPDATE generations SET mean = 9e999 WHERE run_id = ?",
        "its mean is inf",
    ),
    "genome-short": (
        "UPDATE best_genomes SET genome = zeroblob(40) WHERE run_id = ?",
        "its best genome holds 40 bytes",
    ),
    "population-short": (
        "UPDATE populations SET genomes = zeroblob(40) WHERE run_id = ?",
        "its population holds 40 bytes",
    ),
    "shape-damaged": (
        "UPDATE populations SET shape = '[[' WHERE run_id = ?",
        "damaged shape",
    ),
}


@pytest.mark.parametrize("case", DAMAGE)
def test_a_damaged_run_is_one_line_and_the_other_stays_readable(
    two_runs, tmp_path, capsys, case
):
    db, (bad, good) = tmp_path / "two.db", two_runs[1]
    db.write_bytes(two_runs[0].read_bytes())
    sql, needle = DAMAGE[case]
    with sqlite3.connect(db) as c:
        c.execute(sql, (bad,))
    before = sha(db)
    outcomes = []
    for args in (
        ["show", db, "--run-id", bad],
        ["replay", db, "--run-id", bad, "--out", tmp_path / "r.html"],
        [
            "record",
            db,
            "--run-id",
            bad,
            "--generation",
            "1",
            "--index",
            "0",
            "--out",
            tmp_path / "r.npz",
        ],
    ):
        code, _, err = run_cli(capsys, *args)
        outcomes.append(code)
        if code:
            one_error(code, err, str(db), bad[:8], needle)
    assert 2 in outcomes
    code, out, err = run_cli(capsys, "show", db)  # the listing: every run
    assert good[:6] in out and bad[:6] in out
    assert code == 0 or one_error(code, err, needle)
    code, out, err = run_cli(capsys, "show", db, "--run-id", good)
    assert code == 0 and "best" in out, err
    code, _, err = run_cli(
        capsys, "replay", db, "--run-id", good, "--out", tmp_path / "good.html"
    )
    assert code == 0, err
    assert sha(db) == before


@pytest.mark.parametrize(
    "damage, needle",
    [
        ("best = 'abc'", "its best is 'abc', not a finite number"),
        ("mean = 9e999", "its mean is inf, not a finite number"),
        ("best_index = 2.5", "its best_index is 2.5, not a whole number"),
        ("eval_seconds = x'00'", "its eval_seconds is b'\\x00'"),
    ],
)
def test_export_of_a_damaged_generation_is_one_line_naming_the_run(
    two_runs, tmp_path, capsys, damage, needle
):
    """`stickles export` and the DataFrames read a generation row through
    the check `show` uses: one line naming the file, the run and the
    generation, and nothing written."""
    db, (bad, _) = tmp_path / "two.db", two_runs[1]
    db.write_bytes(two_runs[0].read_bytes())
    with sqlite3.connect(db) as c:
        c.execute(
            f"UPDATE generations SET {damage} WHERE run_id = ? AND gen = 1", (bad,)
        )
    before = sha(db)
    for table in ("runs", "generations"):
        out = tmp_path / f"{table}.csv"
        code, _, err = run_cli(capsys, "export", db, "--table", table, "--out", out)
        line = one_error(code, err, str(db), f"run {bad!r}, generation 1", needle)
        assert not out.exists()
    code, _, err = run_cli(capsys, "show", db, "--run-id", bad)
    assert one_error(code, err) == line  # the same check, the same words
    from stickles.report.results import generations

    with pytest.raises(StickleError, match=f"run '{bad}', generation 1"):
        generations(db)
    assert sha(db) == before


# -- the writer lock ---------------------------------------------------------


def tiny(tmp_path: Path) -> Path:
    world = tmp_path / "w.toml"
    world.write_text("fps = 60\nduration = 0.1\nrotation = true\n")
    exp = tmp_path / "e.toml"
    exp.write_text(
        f"world = '{world}'\nengine = 'numpy'\ngenerations = 2\n"
        "[ga]\ninitial_population = 6\ntop_k = 2\n"
    )
    return exp


@pytest.mark.parametrize("kind", ["symlink", "hardlink", "foreign"])
def test_the_lock_never_writes_through_a_link_or_over_another_file(
    tmp_path, capsys, kind
):
    exp = tiny(tmp_path)
    run = tmp_path / "run"
    code, _, err = run_cli(
        capsys, "evolve", "--config", exp, "--out", run, "--generations", "1"
    )
    assert code == 0, err
    db, lock = run / "run.db", run / "run.db.lock"
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\nline two\n")
    if kind == "symlink":
        lock.symlink_to(db)
    elif kind == "hardlink":
        os.link(db, lock)
    else:
        lock.write_bytes(notes.read_bytes())
    before = sha(db), sha(lock)
    code, _, err = run_cli(capsys, "evolve", "--resume", run)
    why = {
        "symlink": "is a symbolic link",
        "hardlink": "not a plain file",
        "foreign": "holds something else",
    }[kind]
    one_error(code, err, str(lock), why)
    assert (sha(db), sha(lock)) == before
    assert lock.is_symlink() == (kind == "symlink")


NO_FCNTL = (
    "import sys; sys.modules['fcntl'] = None\n"
    "from stickles.results import lock as writelock\n"
    "assert writelock.primitive() is writelock._lockf\n"
)


def test_without_fcntl_the_lock_refuses_a_second_writer_and_dies_with_its_holder(
    tmp_path,
):
    db = tmp_path / "run.db"
    hold = NO_FCNTL + (
        f"writelock.WriterLock({str(db)!r}).acquire()\n"
        "print('held', flush=True)\nimport time; time.sleep(60)\n"
    )
    take = NO_FCNTL + (
        "from stickles.errors import StickleError\n"
        f"lock = writelock.WriterLock({str(db)!r})\n"
        "try:\n    lock.acquire()\nexcept StickleError as e:\n    print(e)\n"
        "else:\n    print('took it')\n"
        f"    try:\n        writelock.WriterLock({str(db)!r}).acquire()\n"
        "    except StickleError as e:\n        print('again:', e)\n"
        "    lock.release()\n"
    )
    env = {**os.environ, "PYTHONPATH": str(HOST)}
    holder = subprocess.Popen(
        [sys.executable, "-c", hold], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        second = subprocess.run(
            [sys.executable, "-c", take],
            capture_output=True,
            text=True,
            env=env,
            check=True,
        ).stdout
        assert f"is being written by pid {holder.pid} on host" in second
    finally:
        holder.kill()
        holder.wait()
    third = subprocess.run(
        [sys.executable, "-c", take],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout.splitlines()
    assert third[0] == "took it"
    assert third[1].startswith("again: ") and "is being written by pid" in third[1]
    assert not (tmp_path / "run.db.lock").exists()


# -- claims and sweep files --------------------------------------------------

CLAIM = (
    'alpha = 0.05\n[[claim]]\nname = "c"\nstatistic = "last_best"\n'
    'test = "{test}"\ndirection = "greater"\n{more}\n'
    'a = {{ {a} = 2 }}\nb = {{ "controller.ns" = 3 }}\n'
)


@pytest.mark.parametrize(
    "test, more, a, needle",
    [
        ("welch", "", ".".join(["x"] * 3000), "nested 300"),
        ("tost", "margin = inf", '"controller.ns"', "'margin' must be a finite number"),
        ("tost", "margin = nan", '"controller.ns"', "'margin' must be a finite number"),
        (
            "tost",
            "ratio_margin = inf",
            '"controller.ns"',
            "'ratio_margin' must be a finite number",
        ),
    ],
)
def test_claims_files_refuse_runaway_nesting_and_non_finite_margins(
    tmp_path, test, more, a, needle
):
    path = tmp_path / "claims.toml"
    text = CLAIM.format(test=test, more=more, a=a)
    if test == "tost":  # an equivalence test has no direction
        text = text.replace('direction = "greater"\n', "")
    path.write_text(text)
    with pytest.raises(StickleError, match=re.escape(needle)) as e:
        load_claims(path)
    assert str(path) in str(e.value)


@pytest.mark.parametrize(
    "values, needle",
    [
        ("[4, 4.0]", "value 4.0 is listed twice (4 and 4.0 are one value)"),
        ("[3, 4, 4]", "value 4 is listed twice"),
    ],
)
def test_a_sweep_axis_value_given_twice_is_refused(tmp_path, capsys, values, needle):
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f"base = '{tiny(tmp_path)}'\nseeds = 1\ngenerations = 1\n"
        f"[axes]\n'controller.ns' = {values}\n"
    )
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", tmp_path / "s.db")
    one_error(code, err, str(sweep), "axis 'controller.ns'", needle)
    assert not (tmp_path / "s.db").exists()


def test_a_deeply_nested_sweep_file_is_one_line(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text("[axes]\n" + ".".join(["k"] * 5000) + " = [1]\n")
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", tmp_path / "s.db")
    one_error(code, err, str(sweep), "nested")


# -- every command that allocates is bounded -------------------------------


# verify splits --n evenly over every shipped body, world and NS (rounded up)
VERIFY_PER_CASE = -(
    -100_000_000 // (len(SHIPPED_BODIES) * len(SHIPPED_WORLDS) * len(DEFAULT_NS))
)


@pytest.mark.parametrize(
    "args, needle",
    [
        (
            ["bench", "--batch", "1000000000", "--engines", "numpy"],
            "bench --batch 1000000000 --frames 900 --ns 3: needs about",
        ),
        (["bench", "--ns", "1000000", "--engines", "numpy"], "--ns must be >= 1 and"),
        (
            ["verify", "--n", "100000000"],
            f"verify --n 100000000: {VERIFY_PER_CASE} stickles",
        ),
    ],
)
def test_bench_and_verify_are_refused_before_allocating(capsys, args, needle):
    code, out, err = run_cli(capsys, *args)
    one_error(code, err, needle)
    assert out == ""


def test_plot_and_compare_strategies_estimate_what_they_read(
    two_runs, capsys, tmp_path, monkeypatch
):
    db = two_runs[0]
    monkeypatch.setenv("STICKLES_MAX_MEMORY", "1K")
    code, _, err = run_cli(capsys, "plot", db, "--out", tmp_path / "p.png")
    one_error(code, err, "plot: needs about", "more than the 1.0 KiB available")
    code, _, err = run_cli(capsys, "compare-strategies", db)
    one_error(code, err, f"compare-strategies {db}: needs about")
    monkeypatch.delenv("STICKLES_MAX_MEMORY")
    code, _, err = run_cli(capsys, "plot", db, "--out", tmp_path / "p.png")
    assert code == 0, err
