"""What a user types cannot crash it, exhaust the machine or destroy a run:
output paths, resource bounds, value ranges, one writer per results file and
read-only readers, one named test per class."""

import hashlib
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import cannot_run_here, one_error, run_cli

from stickles import config, tomlio
from stickles.cli import main
from stickles.outputs import check_file
from stickles.results.lock import WriterLock, lock_path
from stickles.results.store import Store, open_store
from stickles.sweep import driver as sweep_driver

WORLD = "fps = 60\nduration = {duration}\nrotation = true\n"
PYTHON = [sys.executable, "-m", "stickles"]


def tree(folder: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file under `folder`."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def experiment(folder: Path, generations: int = 2, frames: int = 6) -> Path:
    world = folder / "tiny-world.toml"
    world.write_text(WORLD.format(duration=frames / 60))
    exp = folder / "tiny.toml"
    exp.write_text(
        f"world = '{world}'\nengine = 'numpy'\ngenerations = {generations}\n"
        "[ga]\ninitial_population = 6\ntop_k = 2\n"
    )
    return exp


def sweep_file(folder: Path, extra: str = "") -> Path:
    path = folder / "tiny-sweep.toml"
    path.write_text(
        f"base = '{experiment(folder)}'\nseeds = 2\ngenerations = 2\n{extra}"
        "[axes]\n'controller.ns' = [2, 3]\n"
    )
    return path


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    """A finished run folder and a finished sweep's results file."""
    folder = tmp_path_factory.mktemp("stores")
    exp = experiment(folder)
    run = folder / "run"
    with pytest.raises(SystemExit):
        main(["evolve", "--config", str(exp), "--out", str(run)])
    db = folder / "sweep.db"
    with pytest.raises(SystemExit):
        main(["sweep", "run", str(sweep_file(folder)), "--db", str(db)])
    return {"folder": folder, "run": run, "db": db, "exp": exp}


# -- output paths ----------------------------------------------------------


def output_commands(stores, target: Path) -> list[list]:
    run, db = stores["run"], stores["db"]
    return [
        ["record", run, "--generation", "1", "--index", "0", "--out", target],
        ["replay", run, "--out", target],
        ["replay", run, "--gif", target],
        ["plot", run, "--out", target],
        ["sweep", "report", db, "--out", target],
        ["evolve", "--config", stores["exp"], "--out", target],
    ]


@pytest.mark.parametrize("case", ["under-a-file", "in-proc", "at-the-wrong-kind"])
def test_bad_output_paths_are_one_line_before_any_work(stores, tmp_path, capsys, case):
    plain = tmp_path / "plain"
    plain.write_text("x")
    suffixes = [".npz", ".html", ".gif", ".png", "", ""]  # output_commands' order
    for args, suffix in zip(output_commands(stores, Path()), suffixes, strict=True):
        if case == "under-a-file":
            target, needle = plain / f"x{suffix}", f"{plain} is a file, not a folder"
        elif case == "in-proc":
            target = Path("/proc/stickles-none") / f"x{suffix}"
            needle = "cannot write in the folder /proc"
        elif suffix:  # a file output at a folder
            target, needle = tmp_path / f"dir{suffix}", "is a folder"
            target.mkdir(exist_ok=True)
        else:  # a folder output at a file
            target, needle = plain, "is a file, not a folder"
        before = tree(stores["folder"])
        code, _, err = run_cli(capsys, *args[:-1], target)
        one_error(code, err, str(target), needle)
        assert tree(stores["folder"]) == before


def test_an_output_never_replaces_the_results_file(stores, capsys):
    run = stores["run"]
    before = tree(stores["folder"])
    db = run / "run.db"
    for args in (
        ["replay", run, "--out", db],
        ["plot", run, "--out", db],
        ["record", run, "--generation", "0", "--index", "0", "--out", db],
    ):
        code, _, err = run_cli(capsys, *args)
        one_error(code, err, str(db), "give a name ending in")
    link = stores["folder"] / "link.html"
    link.symlink_to(db)
    try:
        code, _, err = run_cli(capsys, "replay", run, "--out", link, "--force")
        one_error(code, err, "is a results database: it is never overwritten")
    finally:
        link.unlink()
    assert tree(stores["folder"]) == before


def test_an_existing_output_is_replaced_only_by_its_own_kind(stores, tmp_path, capsys):
    run = stores["run"]
    png = tmp_path / "fig.png"
    png.write_text("my notes, not a picture")
    code, _, err = run_cli(capsys, "plot", run, "--out", png)
    one_error(code, err, "exists and is not a PNG image", "--force")
    assert png.read_text() == "my notes, not a picture"
    code, _, _ = run_cli(capsys, "plot", run, "--out", png, "--force")
    assert code == 0 and png.read_bytes().startswith(b"\x89PNG")
    code, _, _ = run_cli(capsys, "plot", run, "--out", png)  # a PNG: replaced
    assert code == 0
    report = tmp_path / "report"
    report.mkdir()
    (report / "cells.csv").write_bytes(b"SQLite format 3\x00 not a table")
    code, _, err = run_cli(
        capsys, "sweep", "report", stores["db"], "--out", report, "--force"
    )
    one_error(code, err, "cells.csv", "never overwritten")


def test_output_messages_name_the_path_and_the_reason(tmp_path):
    with pytest.raises(
        Exception,
        match=r"--out .*x\.db: the file written is a "
        r"PNG image or a PDF figure or an SVG figure",
    ):
        check_file(tmp_path / "x.db", (".png", ".pdf", ".svg"))


UNPRIVILEGED = (
    "this user (root) writes in a mode 555 folder: run the "
    "unprivileged tests as another user (.ci/run does)"
)


@pytest.mark.unprivileged
def test_a_read_only_folder_is_a_permission_error(stores, tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        if os.access(locked, os.W_OK):
            cannot_run_here(UNPRIVILEGED)
        code, _, err = run_cli(capsys, "plot", stores["run"], "--out", locked / "x.png")
        one_error(code, err, "permission denied")
        code, _, err = run_cli(
            capsys, "evolve", "--config", stores["exp"], "--out", locked / "run"
        )
        one_error(code, err, "permission denied")
    finally:
        locked.chmod(0o755)


# -- resource bounds -------------------------------------------------------


def test_a_long_world_is_refused_by_its_estimate_before_allocating(tmp_path, capsys):
    exp = experiment(tmp_path)
    world = tmp_path / "tiny-world.toml"
    world.write_text(WORLD.format(duration=86400.0))  # in range: 5 184 000 frames
    code, _, err = run_cli(capsys, "evolve", "--config", exp, "--out", tmp_path / "run")
    one_error(code, err, "5184000 frames", "cap of 100000", "STICKLES_MAX_FRAMES")
    assert not (tmp_path / "run").exists()
    for duration, needle in (
        ("1e6", "<= 86400 s"),
        ("inf", "finite"),
        ("1e9", "<= 86400 s"),
    ):
        world.write_text(WORLD.format(duration=duration))
        code, _, err = run_cli(
            capsys, "evolve", "--config", exp, "--out", tmp_path / "run"
        )
        one_error(code, err, "key 'duration'", needle)


def test_the_memory_estimate_and_its_limit_are_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("STICKLES_MAX_MEMORY", "64K")
    code, _, err = run_cli(
        capsys, "evolve", "--config", experiment(tmp_path), "--out", tmp_path / "run"
    )
    one_error(
        code,
        err,
        "needs about",
        "more than the 64.0 KiB available",
        "STICKLES_MAX_MEMORY",
    )
    monkeypatch.setenv("STICKLES_MAX_MEMORY", "lots")
    code, _, err = run_cli(
        capsys, "evolve", "--config", experiment(tmp_path), "--out", tmp_path / "run"
    )
    one_error(code, err, "STICKLES_MAX_MEMORY", "'lots'")


def test_a_huge_grid_is_refused_before_any_file_is_read(tmp_path, capsys, monkeypatch):
    reads = []
    real = tomlio.read_toml
    monkeypatch.setattr(config, "read_toml", lambda p: reads.append(p) or real(p))
    values = list(range(1, 101))
    path = tmp_path / "huge.toml"
    path.write_text(
        f"[axes]\n'controller.ns' = {values}\n'ga.top_k' = {values}\n"
        f"'ga.elite' = {values}\n"
    )
    code, _, err = run_cli(capsys, "sweep", "run", path, "--db", tmp_path / "x.db")
    one_error(code, err, "1000000 runs", "cap of 100000", "STICKLES_MAX_RUNS")
    path.write_text("seeds = 1000000000000\n")
    code, _, err = run_cli(capsys, "sweep", "run", path, "--db", tmp_path / "x.db")
    one_error(code, err, "1000000000000 runs")
    assert reads == [] and not (tmp_path / "x.db").exists()


def test_a_grid_reads_each_body_and_world_once(tmp_path, monkeypatch):
    reads = []
    real = tomlio.read_toml
    monkeypatch.setattr(config, "read_toml", lambda p: reads.append(p) or real(p))
    import stickles.world as world_module

    monkeypatch.setattr(world_module, "read_toml", lambda p: reads.append(p) or real(p))
    from stickles.sweep.spec import load_sweep

    sweep = load_sweep(sweep_file(tmp_path, "frames = 3\n"))
    assert len(sweep.runs) == 4
    files = [str(p) for p in reads]
    assert len(files) == len(set(files))  # every file once, however many cells


# -- value ranges ----------------------------------------------------------


BODY = """[[bone]]
name = "torso"
length = {length}
mass = {mass}
direction = {direction}
"""


@pytest.mark.parametrize(
    "length, mass, direction, needles",
    [
        ("0.5", "1e308", "[0, 0, 1]", ["key 'mass'", "<= 10000 kg"]),
        ("1e300", "1", "[0, 0, 1]", ["key 'length'", "<= 100 m"]),
        ("nan", "1", "[0, 0, 1]", ["key 'length'", "finite"]),
        ("0.5", "1", "[1e200, 0, 0]", ["key 'direction'", "<= 1000"]),
        ("0.5", "1", "[1e-300, 0, 0]", ["key 'direction'", "length of at least"]),
    ],
)
def test_body_numbers_outside_their_ranges_are_one_line(
    tmp_path, capsys, length, mass, direction, needles
):
    body = tmp_path / "b.toml"
    body.write_text(BODY.format(length=length, mass=mass, direction=direction))
    code, _, err = run_cli(
        capsys, "evolve", "--body", body, "--engine", "numpy", "--out", tmp_path / "run"
    )
    one_error(code, err, str(body), *needles)


@pytest.mark.parametrize(
    "key, value, needle",
    [
        ("gravity", "inf", "finite"),
        ("gravity", "1e9", "<= 1000"),
        ("cushion", "-0.0", ">= 1e-06"),
        ("period", "nan", "finite"),
    ],
)
def test_world_numbers_outside_their_ranges_are_one_line(
    tmp_path, capsys, key, value, needle
):
    world = tmp_path / "w.toml"
    world.write_text(f"{key} = {value}\n")
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--world",
        world,
        "--engine",
        "numpy",
        "--out",
        tmp_path / "run",
    )
    one_error(code, err, str(world), f"key {key!r}", needle)


def test_a_file_that_is_not_utf8_is_one_line_naming_it(tmp_path, capsys):
    body = tmp_path / "latin1.toml"
    body.write_bytes("name = 'k\xf6rper'\n".encode("latin-1"))
    code, _, err = run_cli(capsys, "evolve", "--body", body, "--out", tmp_path / "run")
    one_error(code, err, str(body), "not UTF-8 text (byte 0xf6 at offset 9)")
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    code, _, err = run_cli(
        capsys, "evolve", "--config", folder, "--out", tmp_path / "run"
    )
    one_error(code, err, str(folder))


# -- one writer per results file -------------------------------------------


def test_a_held_lock_refuses_a_second_writer_naming_the_holder(
    stores, tmp_path, capsys
):
    out = tmp_path / "run"
    out.mkdir()
    holder = f"pid {os.getpid()} on host {socket.gethostname()}"
    with WriterLock(out / "run.db"):
        code, _, err = run_cli(
            capsys, "evolve", "--config", stores["exp"], "--out", out
        )
        one_error(code, err, f"{out / 'run.db'} is being written by {holder}")
    assert sorted(os.listdir(out)) == []  # the lock file went with its holder
    db = stores["db"]
    before = tree(stores["folder"])
    with WriterLock(db):
        code, _, err = run_cli(capsys, "sweep", "run", sweep_file(tmp_path), "--db", db)
        one_error(code, err, "is being written by", holder)
    with WriterLock(stores["run"] / "run.db"):
        code, _, err = run_cli(capsys, "evolve", "--resume", stores["run"])
        one_error(code, err, "is being written by", holder)
    assert tree(stores["folder"]) == before


def test_a_killed_holder_does_not_block_the_next_writer(stores, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    code = (
        "import sys, time; from stickles.results.lock import WriterLock; "
        f"WriterLock({str(out / 'run.db')!r}).acquire(); print('held', "
        "flush=True); time.sleep(60)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "held"
        code_, _, err = run_cli(
            capsys, "evolve", "--config", stores["exp"], "--out", out
        )
        one_error(code_, err, f"pid {proc.pid}")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert lock_path(out / "run.db").exists()  # left behind by the killed holder
    code_, _, _ = run_cli(capsys, "evolve", "--config", stores["exp"], "--out", out)
    assert code_ == 0 and not lock_path(out / "run.db").exists()


def test_two_evolves_started_together_give_one_run(stores, tmp_path):
    exp = experiment(tmp_path, generations=8, frames=30)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    for attempt in range(3):
        out = tmp_path / f"race{attempt}"
        procs = [
            subprocess.Popen(
                [*PYTHON, "evolve", "--config", str(exp), "--out", str(out)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
            for _ in range(2)
        ]
        results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
        codes = sorted(code for code, _ in results)
        assert codes == [0, 2], results
        loser = next(err for code, err in results if code == 2)
        line = one_error(2, loser)
        assert "is being written by pid" in line or "already exists" in line, line
        with open_store(out) as store:
            assert len(store.runs()) == 1 and store.run().status == "done"


def test_resume_with_a_run_id_finishes_a_sweeps_runs(
    stores, tmp_path, capsys, monkeypatch
):
    sweep = sweep_file(tmp_path)
    db = tmp_path / "cut.db"
    real = sweep_driver.write_slice

    def interrupting(store, sweep_id, plans, shard, *rest):
        interrupting.shards.add(shard.shard_id)
        if len(interrupting.shards) == 2:  # the second shard's first write
            raise KeyboardInterrupt
        return real(store, sweep_id, plans, shard, *rest)

    interrupting.shards = set()
    monkeypatch.setattr(sweep_driver, "write_slice", interrupting)
    code, _, _ = run_cli(capsys, "sweep", "run", sweep, "--db", db, "--shard-runs", "2")
    assert code == 130
    with open_store(db) as s:
        left = sorted(r.run_id for r in s.runs() if r.status != "done")
    assert len(left) == 2  # the second shard's runs: its write rolled back
    code, _, err = run_cli(capsys, "evolve", "--resume", db)
    one_error(code, err, "holds 4 runs", "--run-id")
    code, out, _ = run_cli(capsys, "evolve", "--resume", db, "--run-id", left[0][:8])
    assert code == 0 and f"run {left[0]}" in out
    monkeypatch.setattr(sweep_driver, "write_slice", real)
    code, out, _ = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    assert code == 0 and "3 done, 1 to run" in out
    code, _, _ = run_cli(capsys, "sweep", "run", sweep, "--db", tmp_path / "all.db")
    with open_store(db) as cut, open_store(tmp_path / "all.db") as whole:
        assert not cut.has_populations(left[0])  # as its sweep keeps them
        for info in whole.runs():
            a, b = (
                [(g.gen, g.best, g.mean, g.worst) for g in s.generations(info.run_id)]
                for s in (cut, whole)
            )
            assert a == b and cut.run(info.run_id).status == "done"
        cells = cut.db.execute(
            "SELECT cell FROM sweep_runs WHERE run_id = ?", (left[0],)
        ).fetchone()
        assert json.loads(cells[0]) in ({"controller.ns": 2}, {"controller.ns": 3})
    code, out, _ = run_cli(capsys, "sweep", "status", db)
    assert "4 runs: 4 done" in out


def test_resuming_a_sweeps_finished_run_changes_nothing(stores, capsys):
    db = stores["db"]
    before = tree(stores["folder"])
    with open_store(db) as store:
        run_id = store.runs()[0].run_id
    code, out, _ = run_cli(capsys, "evolve", "--resume", db, "--run-id", run_id)
    assert code == 0 and "generations are done" in out
    assert tree(stores["folder"]) == before


# -- read-only readers -----------------------------------------------------


def test_readers_create_and_change_nothing(stores, tmp_path, capsys):
    run, db = stores["run"], stores["db"]
    before = tree(stores["folder"])
    for args in (
        ["show", run],
        ["show", db],
        [
            "record",
            run,
            "--generation",
            "1",
            "--index",
            "0",
            "--out",
            tmp_path / "t.npz",
        ],
        ["replay", run, "--out", tmp_path / "r.html"],
        ["plot", run, db, "--out", tmp_path / "p.png"],
        ["sweep", "status", db],
        ["sweep", "report", db, "--out", tmp_path / "report"],
    ):
        code, _, err = run_cli(capsys, *args)
        assert code == 0, err
        assert tree(stores["folder"]) == before, args


def test_show_on_an_empty_file_writes_no_schema(tmp_path, capsys):
    empty = tmp_path / "empty.db"
    empty.touch()
    code, _, err = run_cli(capsys, "show", empty)
    one_error(code, err, "an empty file, not a stickles run database")
    assert empty.stat().st_size == 0 and os.listdir(tmp_path) == ["empty.db"]


def test_a_wal_file_without_its_journal_is_read_without_writing(
    stores, tmp_path, capsys
):
    copy = tmp_path / "run"
    copy.mkdir()
    (copy / "run.db").write_bytes((stores["run"] / "run.db").read_bytes())
    db = sqlite3.connect(copy / "run.db")
    db.execute("PRAGMA journal_mode = WAL")
    db.close()  # the last connection: it takes -wal and -shm with it
    assert sorted(os.listdir(copy)) == ["run.db"]
    before = tree(copy)
    code, out, err = run_cli(capsys, "show", copy)
    assert code == 0 and "status done" in out, err
    assert tree(copy) == before and sorted(os.listdir(copy)) == ["run.db"]


@pytest.mark.unprivileged
def test_a_read_only_store_is_read(stores, tmp_path, capsys):
    copy = tmp_path / "ro"
    copy.mkdir()
    (copy / "run.db").write_bytes((stores["run"] / "run.db").read_bytes())
    (copy / "run.db").chmod(0o444)
    copy.chmod(0o555)
    try:
        if os.access(copy, os.W_OK):
            cannot_run_here(UNPRIVILEGED)
        for args in (
            ["show", copy],
            [
                "record",
                copy,
                "--generation",
                "0",
                "--index",
                "0",
                "--out",
                tmp_path / "t.npz",
            ],
            ["replay", copy, "--out", tmp_path / "r.html"],
        ):
            code, _, err = run_cli(capsys, *args)
            assert code == 0, err
        code, _, err = run_cli(capsys, "evolve", "--resume", copy)
        one_error(code, err, "permission denied")
        code, _, err = run_cli(capsys, "replay", copy)
        one_error(code, err, "replay.html", "permission denied")
    finally:
        copy.chmod(0o755)
    assert sorted(os.listdir(copy)) == ["run.db"]


def test_usage_errors_are_one_line(capsys):
    for args, needle in (
        (["evolve", "--ns", "abc"], "Invalid value for '--ns'"),
        (["evolve", "--bogus"], "No such option: --bogus"),
        (["nope"], "No such command 'nope'"),
        (["record", "x"], "Missing option"),
    ):
        code, _, err = run_cli(capsys, *args)
        one_error(code, err, needle, "--help")


def test_a_resumed_run_of_a_world_axis_sweep_gets_its_cell(tmp_path):
    """A sweep's run finished by `evolve --resume` gets its sweep_runs row with
    its grid cell, a `world.KEY` axis read from the run's resolved world."""
    from stickles.sweep.resumed import finish_sweep_run

    sweep = tmp_path / "speeds.toml"
    sweep.write_text(
        f"base = '{experiment(tmp_path)}'\nseeds = 1\ngenerations = 2\n"
        "[axes]\n'world.max_joint_speed' = [0, 2.5]\n"
    )
    db = tmp_path / "speeds.db"
    with pytest.raises(SystemExit):
        main(["sweep", "run", str(sweep), "--db", str(db)])
    with Store(db) as store:
        cells = dict(store.db.execute("SELECT run_id, cell FROM sweep_runs"))
        store.db.execute("DELETE FROM sweep_runs")
        for run_id in cells:
            finish_sweep_run(store, run_id, "numpy", 1.0)
        again = dict(store.db.execute("SELECT run_id, cell FROM sweep_runs"))
    assert again == cells
    assert sorted(json.loads(c)["world.max_joint_speed"] for c in again.values()) == [
        0,
        2.5,
    ]
