"""A full disk or a failing write: one `error:` line, the results file still
opens with every generation committed before the fault, an output is either
written whole or left as it was, and a resume after space is freed gives the
uninterrupted run's bits. Faults are injected (SQLite's "database or disk is
full", the OSError(ENOSPC) a full disk gives a file write) and, where this
machine lets the tests mount one, met on a small tmpfs."""

import errno
import hashlib
import shutil
import sqlite3
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers import one_error, run_cli
from matplotlib.figure import Figure

from stickles.cli import main
from stickles.results.store import Store, open_store
from stickles.sweep import driver as sweep_driver
from stickles.sweep import store as sweep_store

WORLD = "fps = 60\nduration = 0.1\nrotation = true\n"


def enospc(*_args, **_kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def experiment(folder: Path, generations: int = 4, population: int = 6) -> Path:
    world = folder / "w.toml"
    world.write_text(WORLD)
    exp = folder / "e.toml"
    exp.write_text(
        f"world = '{world}'\nengine = 'numpy'\ngenerations = {generations}\n"
        f"[ga]\ninitial_population = {population}\ntop_k = 2\n"
    )
    return exp


def sweep_file(folder: Path, seeds: int = 2, extra: str = "") -> Path:
    path = folder / "s.toml"
    path.write_text(
        f"base = '{experiment(folder)}'\nseeds = {seeds}\ngenerations = 3\n"
        f"{extra}[axes]\n'controller.ns' = [2, 3]\n"
    )
    return path


def contents(db: Path) -> list:
    """Every run's status and generations, by name (run ids differ)."""
    with open_store(db) as store:
        out = []
        for info in sorted(store.runs(), key=lambda r: r.name):
            gens = [
                (g.gen, g.best, g.mean, g.median, g.worst, g.best_index)
                for g in store.generations(info.run_id)
            ]
            bests = [store.best_genome(info.run_id, g[0])[0].tobytes() for g in gens]
            out.append((info.name.split("/", 1)[-1], info.status, gens, bests))
        return out


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def full_at(monkeypatch, gen: int, raw: bool = False) -> None:
    """Generation `gen`'s commit meets a full disk: inside its transaction,
    as SQLite reports it (or, raw, as a bare OSError(ENOSPC))."""
    real = Store.commit_generation

    def commit(self, run_id, stats, *args, **kwargs):
        if stats.gen == gen:
            if raw:
                enospc()
            with self.transaction():
                raise sqlite3.OperationalError("database or disk is full")
        return real(self, run_id, stats, *args, **kwargs)

    monkeypatch.setattr(Store, "commit_generation", commit)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """An uninterrupted run and sweep to compare with."""
    folder = tmp_path_factory.mktemp("whole")
    exp = experiment(folder)
    with pytest.raises(SystemExit):
        main(["evolve", "--config", str(exp), "--out", str(folder / "run")])
    with pytest.raises(SystemExit):
        main(["sweep", "run", str(sweep_file(folder)), "--db", str(folder / "s.db")])
    return folder


@pytest.mark.parametrize("raw", [False, True])
def test_evolve_on_a_full_disk_keeps_what_it_committed_and_resumes(
    tmp_path, capsys, monkeypatch, whole, raw
):
    run = tmp_path / "run"
    full_at(monkeypatch, 2, raw)
    code, _, err = run_cli(
        capsys, "evolve", "--config", experiment(tmp_path), "--out", run
    )
    line = one_error(code, err)
    assert (
        "database or disk is full" in line and str(run / "run.db") in line
    ) or "No space left on device" in line
    status, gens = contents(run / "run.db")[0][1:3]
    assert status == "interrupted" and [g[0] for g in gens] == [0, 1]
    assert not (run / "run.db.lock").exists()
    monkeypatch.undo()  # space is freed
    code, _, err = run_cli(capsys, "evolve", "--resume", run)
    assert code == 0, err
    assert contents(run / "run.db")[0][1:] == contents(whole / "run" / "run.db")[0][1:]


def test_a_sweep_on_a_full_disk_keeps_its_shards_and_continues(
    tmp_path, capsys, monkeypatch, whole
):
    db, real = tmp_path / "s.db", sweep_store.write_slice
    shards = set()

    def write_slice(store, sweep_id, plans, shard, *args):
        shards.add(shard.shard_id)
        if len(shards) == 2:  # the second shard's first write
            with store.transaction():
                raise sqlite3.OperationalError("database or disk is full")
        return real(store, sweep_id, plans, shard, *args)

    monkeypatch.setattr(sweep_driver, "write_slice", write_slice)
    sweep = sweep_file(tmp_path)
    code, _, err = run_cli(
        capsys, "sweep", "run", sweep, "--db", db, "--shard-runs", "1"
    )
    one_error(code, err, str(db), "database or disk is full")
    done = [r for r in contents(db) if r[1] == "done"]
    assert 0 < len(done) < 4
    monkeypatch.undo()
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    assert code == 0, err
    assert contents(db) == contents(whole / "s.db")


@pytest.mark.parametrize("command", ["replay", "record", "plot", "report", "gif"])
def test_an_output_meeting_a_full_disk_is_one_line_and_replaces_nothing(
    tmp_path, capsys, monkeypatch, whole, command
):
    run, db = whole / "run", whole / "s.db"
    out = {
        "replay": tmp_path / "r.html",
        "record": tmp_path / "r.npz",
        "plot": tmp_path / "p.png",
        "gif": tmp_path / "a.gif",
        "report": tmp_path / "report",
    }[command]
    args = {
        "replay": ["replay", run, "--out", out],
        "gif": ["replay", run, "--gif", out],
        "record": ["record", run, "--generation", "1", "--index", "0", "--out", out],
        "plot": ["plot", run, "--out", out],
        "report": ["sweep", "report", db, "--out", out],
    }[command]
    code, _, err = run_cli(capsys, *args)  # a first, whole output
    assert code == 0, err
    files = sorted(out.rglob("*")) if out.is_dir() else [out]
    before = {p: sha(p) for p in files}
    db_before = sha(db), sha(run / "run.db")

    def partly(path, *args, **kwargs):  # a few bytes, then the disk is full
        Path(path).write_bytes(b"\0" * 7)
        enospc()

    if command in ("replay", "report"):
        real = Path.write_text

        def write_text(self, *a, **k):
            if self.suffix == ".html":
                real(self, "<html>", encoding="utf-8")
                enospc()
            return real(self, *a, **k)

        monkeypatch.setattr(Path, "write_text", write_text)
    if command in ("plot", "report"):
        monkeypatch.setattr(Figure, "savefig", lambda self, p, **k: partly(p))
    if command == "record":
        monkeypatch.setattr(np, "savez_compressed", lambda p, **k: partly(p))
    if command == "gif":
        from PIL import Image

        monkeypatch.setattr(Image.Image, "save", lambda self, p, **k: partly(p))
    code, _, err = run_cli(capsys, *args, "--force")
    one_error(code, err, "No space left on device")
    after = sorted(out.rglob("*")) if out.is_dir() else [out]
    assert {p: sha(p) for p in after} == before  # no part-file, nothing replaced
    assert (sha(db), sha(run / "run.db")) == db_before


# -- a real, size-limited filesystem -----------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs, where this machine lets the tests mount one."""
    mount = tmp_path / "disk"
    mount.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=4M", "tmpfs", str(mount)],
        capture_output=True,
    )
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_real_full_disk_during_evolve_and_a_resume_once_space_is_freed(
    small_disk, tmp_path, capsys
):
    exp = experiment(tmp_path, generations=30, population=100)
    whole = tmp_path / "whole"
    code, _, err = run_cli(capsys, "evolve", "--config", exp, "--out", whole)
    assert code == 0, err
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * (3 * 2**20))
    run = small_disk / "run"
    code, _, err = run_cli(capsys, "evolve", "--config", exp, "--out", run)
    one_error(code, err, "disk is full")
    kept = contents(run / "run.db")[0][2]
    assert 0 < len(kept) < 30
    assert kept == contents(whole / "run.db")[0][2][: len(kept)]
    filler.unlink()
    code, _, err = run_cli(capsys, "evolve", "--resume", run)
    assert code == 0, err
    assert contents(run / "run.db")[0][1:] == contents(whole / "run.db")[0][1:]


def test_a_real_full_disk_during_a_sweep_and_its_report(small_disk, tmp_path, capsys):
    sweep = sweep_file(tmp_path, extra="populations = true\n")
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * (4 * 2**20 - 100 * 2**10))
    db = small_disk / "s.db"
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    one_error(code, err, str(db), "full")
    filler.unlink()
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    assert code == 0, err
    filler.write_bytes(
        b"\0"
        * (
            4 * 2**20
            - sum(p.stat().st_size for p in small_disk.iterdir() if p != filler)
            - 8192
        )
    )
    code, _, err = run_cli(
        capsys, "sweep", "report", db, "--out", small_disk / "report"
    )
    one_error(code, err, "No space left on device")
    assert not list((small_disk / "report").glob(".*part*"))
