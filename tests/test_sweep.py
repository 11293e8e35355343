"""Sweeps: files and grids, lockstep against a lone evolve, the store, resume
after Ctrl-C, a Dask cluster on loopback (a worker killed mid-shard), reports."""

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import quiet

from stickles.cli import main
from stickles.errors import StickleError
from stickles.evolve import resume, write_plot
from stickles.results import write as results_write
from stickles.results.lock import WriterLock, live_holder
from stickles.results.store import open_store
from stickles.stats import Interval, holm, interval
from stickles.sweep import driver as sweep_driver
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import load_sweep

WORLD = """fps = 60
duration = 0.25
cushion = 0.02
period = 1.0
gravity = 9.81
rotation = {rotation}
"""


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    out, err = capsys.readouterr()
    return info.value.code, out, err


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A short experiment (8 then 8 stickles, 15 frames, 3 generations) and a
    sweep of it: NS 2 and 3 in two worlds, 2 seeds, 8 runs."""
    folder = tmp_path_factory.mktemp("sweep-files")
    worlds = []
    for name, rotation in (("short-rot", "true"), ("short-locked", "false")):
        path = folder / f"{name}.toml"
        path.write_text(WORLD.format(rotation=rotation))
        worlds.append(str(path))
    exp = folder / "exp.toml"
    exp.write_text(
        f"world = '{worlds[0]}'\nengine = 'opencl'\ngenerations = 3\n"
        "[ga]\ninitial_population = 8\ntop_k = 2\n"
    )
    sweep = folder / "tiny.toml"
    sweep.write_text(
        f"base = '{exp}'\nseeds = 2\n[axes]\n"
        f"'controller.ns' = [2, 3]\nworld = {worlds!r}\n"
    )
    return {"exp": exp, "sweep": sweep, "worlds": worlds, "folder": folder}


@pytest.fixture(scope="module")
def local_db(files):
    """The tiny sweep run here, uninterrupted, in one shard."""
    db = files["folder"] / "local.db"
    out = run_sweep(load_sweep(files["sweep"]), db, console=quiet())
    assert (out.written, out.shards) == (8, 1)
    return db


def contents(db) -> dict:
    """Everything deterministic of a sweep file, by run id, after checking
    that every run and generation is there exactly once."""
    with open_store(db) as s:
        runs = s.runs()
        count = dict(
            s.db.execute(
                "SELECT 'generations', count(*) FROM generations UNION ALL"
                " SELECT 'sweep_runs', count(*) FROM sweep_runs UNION ALL"
                " SELECT 'best_genomes', count(*) FROM best_genomes"
            ).fetchall()
        )
        assert count == {
            "generations": 3 * len(runs),
            "sweep_runs": len(runs),
            "best_genomes": 3 * len(runs),
        }
        out = {}
        for r in runs:
            gens = s.generations(r.run_id)
            cell = s.db.execute(
                "SELECT cell FROM sweep_runs WHERE run_id = ?", (r.run_id,)
            ).fetchone()[0]
            best = [s.genome(r.run_id, g.gen, g.best_index)[0].tobytes() for g in gens]
            out[r.run_id] = (
                r.status,
                r.config,
                r.seed,
                cell,
                best,
                [
                    (g.gen, g.best, g.mean, g.median, g.worst, g.best_index)
                    for g in gens
                ],
            )
        return out


# -- sweep files ---------------------------------------------------------------


def test_the_shipped_sweeps_cover_the_paper(files):
    paper = load_sweep("paper")
    axes = dict(paper.spec.axes)
    assert axes["controller.ns"] == (2, 3, 4, 15)
    assert set(axes["world"]) == {"rotating", "torso-locked"}
    bodies = {"stickle", "long-limbs", "short-limbs", "asym-leg", "long-legs"}
    assert set(axes["body"]) == bodies
    exp = paper.runs[0].setup.experiment
    assert (exp.ga.mutation, exp.ga.diversity, exp.ga.initial_population) == (
        0.15,
        0.15,
        64,
    )
    assert exp.precision == "float32" and paper.runs[0].setup.world.frames == 900
    assert len(paper.runs) == 4 * 2 * 5 * len(paper.spec.seeds)
    assert {r.setup.world.max_joint_speed for r in paper.runs} == {4.0}
    literal = load_sweep("paper-unlimited")
    assert {r.setup.world.max_joint_speed for r in literal.runs} == {0.0}
    assert [r.cell["world"] for r in literal.runs] == [
        r.cell["world"] for r in paper.runs
    ]
    ids = [r.run_id for r in paper.runs]
    assert len(set(ids)) == len(ids)
    assert ids == [r.run_id for r in load_sweep("paper").runs]  # deterministic
    smoke = load_sweep("smoke")
    assert len(smoke.runs) == 8 and smoke.runs[0].setup.world.frames == 30


@pytest.mark.parametrize(
    "text, needles",
    [
        ("nope = 1\n", ["unknown key 'nope'"]),
        ("[axes]\n'ga.mutaton' = [0.1]\n", ["axis 'ga.mutaton'", "unknown key"]),
        ("[axes]\nworld = []\n", ["axis 'world'", "non-empty list"]),
        (
            "[axes]\n'controller.ns' = [2, 0]\n",
            ["axis 'controller.ns' value 0", "key 'ns'", ">= 1"],
        ),
        (
            "[axes]\nbody = ['stickle', 'blob']\n",
            ["axis 'body' value 'blob'", "unknown body 'blob'"],
        ),
        (
            "[axes]\nga.mutation = [0.1, 'x']\n",
            ["axis 'ga.mutation' value 'x'", "a number"],
        ),
        (
            "[base.ga]\ntop_k = 2\n[axes]\n'ga.initial_population' = [3, 8]\n"
            "'ga.top_k' = [2, 4]\n",
            ["cell ga.initial_population=3,ga.top_k=4", "key 'top_k'"],
        ),
        ("[axes]\nseed = [1, 2]\n", ["axis 'seed'", "'seeds'"]),
        ("[axes]\nworld = ['rotating', 'rotating']\n", ["value 'rotating'", "twice"]),
        ("seeds = 0\n", ["key 'seeds'"]),
        ("generations = 0\n", ["key 'generations'"]),
        ("base = 'no-such-experiment'\n", ["unknown experiment"]),
    ],
)
def test_bad_sweep_files_stop_with_one_line_before_any_work(
    tmp_path, capsys, text, needles
):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    db = tmp_path / "bad.db"
    code, _, err = run_cli(capsys, "sweep", "run", str(path), "--db", str(db))
    assert code == 2 and "Traceback" not in err
    [line] = err.strip().splitlines()
    assert line.startswith("error: ")
    for needle in needles:
        assert needle in line
    assert not db.exists()


def test_student_t_interval_over_seeds_and_holm():
    for n, t in ((2, 12.7062), (3, 4.3027), (5, 2.7764), (10, 2.2622)):
        i = interval(np.arange(n, dtype=float))
        sd = np.std(np.arange(n), ddof=1)
        assert i.n == n
        assert i.high - i.mean == pytest.approx(t * sd / np.sqrt(n), abs=1e-4)
    i = interval([1.0, np.nan, 3.0])
    assert i.n == 2
    assert (i.mean, i.low, i.high) == pytest.approx(
        (2.0, 2.0 - 12.7062, 2.0 + 12.7062), abs=1e-4
    )
    i = interval([1.0, 2.0, 3.0])
    assert i.mean == 2.0 and i.high - i.mean == pytest.approx(4.3027 / np.sqrt(3), 1e-4)
    assert interval([5.0]) == Interval(1, 5.0, None, None)
    empty = interval([np.nan])
    assert empty.n == 0 and np.isnan(empty.mean) and empty.low is None
    # Holm: sorted 0.01, 0.02, 0.04 of m=3 -> 0.03, 0.04, 0.04 (made monotone)
    assert holm([0.04, 0.01, float("nan"), 0.02]) == pytest.approx(
        [0.04, 0.03, float("nan"), 0.04], nan_ok=True
    )
    assert holm([0.5, 0.9]) == [1.0, 1.0]


# -- lockstep, the store, resume ----------------------------------------------


def test_lockstep_runs_equal_a_lone_stickles_evolve(files, local_db, capsys, tmp_path):
    """Mixed NS and worlds in one launch; each run alone gives the same bits."""
    sweep = load_sweep(files["sweep"])
    with open_store(local_db) as s:
        assert {r.status for r in s.runs()} == {"done"}
        for plan in (sweep.runs[1], sweep.runs[6]):  # NS 2 and 3, both worlds
            exp = plan.setup.experiment
            out = tmp_path / plan.run_id
            code, _, _ = run_cli(
                capsys,
                "evolve",
                "--config",
                str(files["exp"]),
                "--ns",
                str(exp.controller.ns),
                "--world",
                exp.world,
                "--seed",
                str(plan.seed),
                "--out",
                str(out),
            )
            assert code in (0, None)
            with open_store(out) as alone:
                lone = alone.run()
                assert lone.config == plan.setup.to_json()
                pairs = zip(
                    s.generations(plan.run_id),
                    alone.generations(lone.run_id),
                    strict=True,
                )
                for a, b in pairs:
                    assert (a.best, a.mean, a.median, a.worst, a.best_index) == (
                        b.best,
                        b.mean,
                        b.median,
                        b.worst,
                        b.best_index,
                    )
                    ga = s.genome(plan.run_id, a.gen, a.best_index)[0]
                    gb = alone.genome(lone.run_id, b.gen, b.best_index)[0]
                    assert ga.tobytes() == gb.tobytes()


def test_a_sweep_keeping_populations_stores_what_evolve_stores(files, capsys, tmp_path):
    sweep_file = tmp_path / "pops.toml"
    sweep_file.write_text(
        f"base = '{files['exp']}'\nseeds = [5]\npopulations = true\n"
        "[axes]\n'ga.mutation' = [0.15]\n"
    )
    sweep = load_sweep(sweep_file)
    run_sweep(sweep, tmp_path / "pops.db", console=quiet())
    [plan] = sweep.runs
    out = tmp_path / "alone"
    run_cli(
        capsys,
        "evolve",
        "--config",
        str(files["exp"]),
        "--seed",
        "5",
        "--out",
        str(out),
    )
    with open_store(tmp_path / "pops.db") as s, open_store(out) as alone:
        lone = alone.run()
        assert lone.config == plan.setup.to_json() and s.has_populations(plan.run_id)
        for gen in range(3):
            mine = s.population(plan.run_id, gen)
            theirs = alone.population(lone.run_id, gen)
            assert [a.tobytes() for a in mine] == [b.tobytes() for b in theirs]
        assert s.genome(plan.run_id, 2, 7)[1] == mine[1][7]


def test_an_interrupted_sweep_finishes_to_the_same_store(
    files, local_db, capsys, tmp_path, monkeypatch
):
    """Ctrl-C while the second shard's runs are written: the transaction
    takes back the generations it had written, so its runs are all
    'interrupted' with nothing, and the next call finishes them."""
    real_blob, real_write = results_write.to_blob, sweep_driver.write_slice
    shards, blobs = [], []

    def writing(*args):
        shards.append(args[3].shard_id)
        blobs.clear()
        return real_write(*args)

    def interrupting(a):  # the second genome of shard 2's first write
        blobs.append(a)
        if len(set(shards)) == 2 and len(blobs) == 2:
            raise KeyboardInterrupt
        return real_blob(a)

    monkeypatch.setattr(sweep_driver, "write_slice", writing)
    monkeypatch.setattr(results_write, "to_blob", interrupting)
    db = str(tmp_path / "cut.db")
    sweep = str(files["sweep"])
    code, out, _ = run_cli(
        capsys, "sweep", "run", sweep, "--db", db, "--shard-runs", "3"
    )
    assert code == 130 and f"stickles sweep run {sweep} --db {db}" in out
    with open_store(db) as s:
        statuses = sorted(r.status for r in s.runs())
        assert len(s.generations(s.runs()[3].run_id)) == 0  # taken back
    assert statuses == ["done"] * 3 + ["interrupted"] * 3  # shard 3 not started
    code, out, _ = run_cli(capsys, "sweep", "status", db)
    assert "8 runs: 3 done, 0 running, 5 left (3 of them interrupted)" in out
    monkeypatch.setattr(results_write, "to_blob", real_blob)
    code, out, _ = run_cli(
        capsys, "sweep", "run", sweep, "--db", db, "--shard-runs", "3"
    )
    assert code in (0, None) and "5 runs written" in out and "3 were done" in out
    assert contents(db) == contents(local_db)
    code, out, _ = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    assert "8 runs, 8 done, 0 to run" in out and "0 runs written" in out
    assert contents(db) == contents(local_db)


KILLER = """
import os, signal, sys
from stickles.sweep import lockstep
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import load_sweep

lockstep.WRITE_SHARE = float("inf")  # every generation written

def kill(run_id, gen, stats):
    if gen == {gen}:
        os.kill(os.getpid(), signal.SIGKILL)

run_sweep(load_sweep(sys.argv[1]), sys.argv[2], console=None, on_generation=kill,
          flush_seconds=0.0, **{options})
"""


def kill_mid_sweep(sweep, db, gen: int, **options) -> None:
    """`run_sweep` in another process, SIGKILLed by itself as soon as a run's
    generation `gen` is written."""
    script = KILLER.format(gen=gen, options=options)
    proc = subprocess.run(
        [sys.executable, "-c", script, str(sweep), str(db)], capture_output=True
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()[-2000:]


def test_a_killed_sweep_resumes_each_run_from_its_checkpoint(
    files, local_db, tmp_path, capsys
):
    """SIGKILL after generation 1 of the first run is written: its shard's
    runs stay at generation 1 with their checkpoints ('running' in the file),
    and the next call continues them from there, to the same bits."""
    db = tmp_path / "killed.db"
    kill_mid_sweep(files["sweep"], db, 1)
    with open_store(db) as s:
        runs = s.runs()
        assert {r.status for r in runs} == {"running"}
        assert {len(s.generations(r.run_id)) for r in runs} == {2}
        assert {s.checkpoint(r.run_id).next_gen for r in runs} == {2}
    # the writer is dead: its 'running' runs are interrupted, and say how
    # to resume them
    code, out, _ = run_cli(capsys, "sweep", "status", str(db), "--json")
    [sweep] = json.loads(out)["sweeps"]
    assert sweep["runs"] == {
        "total": 8,
        "done": 0,
        "running": 0,
        "interrupted": 8,
        "left": 8,
    }
    assert sweep["interrupted"] == sorted(r.run_id for r in runs)
    assert sweep["resume"] == f"stickles sweep run tiny --db {db}"
    assert sweep["generations"] == {"done": 16, "total": 24}
    assert sweep["eta_seconds"] is None and sweep["rate"]["generations_per_s"] > 0
    code, out, _ = run_cli(capsys, "sweep", "status", str(db))
    assert "8 runs: 0 done, 0 running, 8 left (8 of them interrupted)" in out
    assert f"resume them: stickles sweep run tiny --db {db}" in out
    with WriterLock(db):  # a live writer (this process): they are running
        code, out, _ = run_cli(capsys, "sweep", "status", str(db), "--json")
        [sweep] = json.loads(out)["sweeps"]
        assert sweep["runs"]["running"] == 8 and sweep["eta_seconds"] > 0
    resumed = []
    out = run_sweep(
        load_sweep(files["sweep"]),
        db,
        console=quiet(),
        on_generation=lambda run_id, gen, stats: resumed.append(gen),
    )
    assert (out.written, out.resumed) == (8, 8)
    assert resumed == [2] * 8  # no generation computed twice but the one killed
    assert contents(db) == contents(local_db)
    with open_store(db) as s:
        assert s.db.execute("SELECT count(*) FROM checkpoints").fetchone() == (0,)


def test_a_sweep_continues_a_run_that_evolve_resume_left(files, local_db, tmp_path):
    """A sweep's run stopped (by a kill) and continued one generation by
    `evolve --resume`, then the sweep finishes it: the same bits."""
    db = tmp_path / "mixed.db"
    kill_mid_sweep(files["sweep"], db, 0, shard_runs=3)
    with open_store(db) as s:
        first = s.runs()[0].run_id

    def stop(run_id, gen, stats):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        resume(db, quiet(), on_generation=stop, run_id=first)
    with open_store(db) as s:
        assert len(s.generations(first)) == 2
    run_sweep(load_sweep(files["sweep"]), db, console=quiet())
    assert contents(db) == contents(local_db)


SLOW = """
import sys, time
from stickles.sweep import lockstep
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import load_sweep

lockstep.WRITE_SHARE = float("inf")  # every generation written

pause = float(sys.argv[3])
run_sweep(load_sweep(sys.argv[1]), sys.argv[2], console=None, shard_runs=4,
          on_generation=lambda *_: time.sleep(pause), flush_seconds=0.0)
"""


def slow_sweep(sweep, db, pause: float) -> subprocess.Popen:
    """The sweep in another process, pausing `pause` s after each run's
    generation; returns once that process is writing the file."""
    proc = subprocess.Popen(
        [sys.executable, "-c", SLOW, str(sweep), str(db), str(pause)],
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 120
    while live_holder(db) is None and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    return proc


def test_status_watch_follows_a_sweep_running_in_another_process(
    files, tmp_path, capsys
):
    db = tmp_path / "watched.db"
    proc = slow_sweep(files["sweep"], db, 0.1)
    try:
        code, out, _ = run_cli(
            capsys, "sweep", "status", str(db), "--json", "--watch", "--every", "0.1"
        )
    finally:
        assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()[-2000:]
    looks = [json.loads(line) for line in out.splitlines()]
    done = [
        look["sweeps"][0]["generations"]["done"] if look["sweeps"] else 0
        for look in looks
    ]
    assert done == sorted(done) and done[-1] == 24 and len(set(done)) > 2
    assert looks[-1]["sweeps"][0]["runs"]["done"] == 8
    live = [s for look in looks for s in look["sweeps"] if look["writer"]["alive"]]
    assert any(s["runs"]["running"] == 4 and s["eta_seconds"] for s in live)


# over the tiny sweep: NS 2's cells alone, all four cells, and no cell
CLAIMS = """alpha = 0.05
[[claim]]
name = "ns2-learns"
text = "NS 2 learns in each world"
statistic = "last_best"
baseline = "gen0_best"
test = "paired-t"
direction = "greater"
where = { "controller.ns" = 2 }
each = ["world"]
[[claim]]
name = "ns2-beats-ns3"
text = "NS 2 ends better than NS 3"
statistic = "last_best"
test = "welch"
direction = "greater"
a = { "controller.ns" = 2 }
b = { "controller.ns" = 3 }
[[claim]]
name = "ns7-learns"
text = "NS 7 learns"
statistic = "last_best"
baseline = "gen0_best"
test = "paired-t"
direction = "greater"
where = { "controller.ns" = 7 }
"""


@pytest.fixture
def claims_file(tmp_path):
    path = tmp_path / "claims.toml"
    path.write_text(CLAIMS)
    return path


def reported_claims(capsys, db, claims, out) -> dict[str, list[str]]:
    """`sweep report DB --claims`'s verdict and Holm p-values per claim, as
    the claims table shows them."""
    from stickles.report.views import fmt_p

    code, _, err = run_cli(
        capsys, "sweep", "report", str(db), "--claims", str(claims), "--out", str(out)
    )
    assert code == 0, err
    with open(out / "claims.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["block"] == "all"]

    def p(text):  # NaN is written as an empty field
        return fmt_p(float(text or "nan"))

    return {
        r["claim"]: [r["verdict"], p(r["p_holm"]), p(r["p_against_holm"])] for r in rows
    }


def shown_claims(claims: dict) -> dict[str, list[str]]:
    """The dashboard's verdict and Holm p-values per claim."""
    col = claims["columns"].index
    return {
        row[0].split(":")[0]: [
            row[col("verdict")],
            row[col("p for")],
            row[col("p against")],
        ]
        for row in claims["rows"]
    }


def test_the_dashboard_shows_each_claims_verdict_once_its_cells_are_done(
    files, local_db, tmp_path, capsys, claims_file
):
    import shutil
    import sqlite3

    from stickles.report.serve import Dashboard

    partial = tmp_path / "partial.db"
    shutil.copyfile(local_db, partial)
    with sqlite3.connect(partial) as db:  # NS 3's runs in the second world left
        db.execute(
            "UPDATE runs SET status = 'running' WHERE run_id IN (SELECT run_id"
            " FROM sweep_runs WHERE json_extract(cell, '$.\"controller.ns\"') = 3"
            " AND json_extract(cell, '$.world') = ?)",
            (files["worlds"][1],),
        )
    db.close()
    before = partial.read_bytes()
    shown = Dashboard(partial, claims=str(claims_file)).data()["claims"]
    assert shown["file"] == "claims.toml" and shown["waiting"] == [0, 2, 0]
    reported = reported_claims(capsys, partial, claims_file, tmp_path / "r1")
    got = shown_claims(shown)
    assert got["ns2-beats-ns3"] == ["waiting for 2 runs", "", ""]
    assert got["ns7-learns"] == ["not in this sweep", "", ""]
    for name in ("ns2-learns", "ns7-learns"):
        assert got[name] == reported[name]
    assert got["ns2-learns"][0] in ("reproduced", "refuted", "inconclusive")
    assert partial.read_bytes() == before  # read-only
    done = Dashboard(local_db, claims=str(claims_file)).data()["claims"]
    assert done["waiting"] == [0, 0, 0] and "Holm" in done["rule"]
    assert shown_claims(done) == reported_claims(
        capsys, local_db, claims_file, tmp_path / "r2"
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(CLAIMS.replace("alpha = 0.05", "alpha = 2"))
    code, _, err = run_cli(
        capsys, "sweep", "serve", str(local_db), "--port", "0", "--claims", str(bad)
    )
    assert code == 2 and len(err.strip().splitlines()) == 1 and "alpha" in err


def has_sweep(db) -> bool:
    """Whether `sweep status` sees a sweep in db (whose writer may hold the
    file before its schema is in)."""
    from stickles.report.status import status_of

    try:
        return bool(status_of(db)["sweeps"])
    except StickleError:
        return False


def test_the_dashboard_shows_a_sweep_advancing_in_another_process(
    files, tmp_path, browser, capsys, claims_file
):
    from stickles.report.serve import make_server

    db = tmp_path / "live.db"
    proc = slow_sweep(files["sweep"], db, 0.3)
    try:
        deadline = time.monotonic() + 60
        while not has_sweep(db):
            assert time.monotonic() < deadline
            time.sleep(0.05)
        server = make_server(db, port=0, claims=str(claims_file))
        threading.Thread(target=server.serve_forever, daemon=True).start()
        base = f"http://127.0.0.1:{server.server_address[1]}/"
        page = browser.open(base, (1000, 800))
        page.evaluate("window.unreloaded = true")
        done = "Number(document.getElementById('progress').textContent"
        done += ".match(/generations (\\d+) of 24/)?.[1] ?? -1)"
        verdicts = (
            "[...document.querySelectorAll('#claims tr')]"
            ".map(tr => tr.children[1].textContent)"
        )
        first, early = page.wait_for(
            f"{done} > 0 && {done} < 24 && {verdicts}.length && [{done}, {verdicts}]",
            60,
        )
        assert early[1].startswith("waiting for ") and early[2] == "not in this sweep"
        later = page.wait_for(f"{done} > {first} && {done}", 60)
        running = page.evaluate("document.getElementById('writer').textContent")
        assert later > first and running.startswith("being written by pid")
        page.wait_for(
            "document.getElementById('progress').textContent"
            ".includes('(100.0%): done')",
            120,
        )
        page.wait_for(
            "document.querySelectorAll('#figure7 path.series').length > 0"
            " && !document.getElementById('summary').hidden"
            " && document.getElementById('summary').naturalWidth > 0",
            60,
        )
        page.wait_for(
            "document.getElementById('claimsnote').textContent"
            ".includes('final, the report')",
            60,
        )
        assert page.evaluate("window.unreloaded") is True
        final = page.evaluate(verdicts)
        links = page.evaluate(
            "[...document.querySelectorAll('#cells a')].map(a => a.href)"
        )
        assert len(links) == 4 and all(u.startswith(base + "replay/") for u in links)
        assert page.errors == []
        assert all(u.startswith(base) for u in page.requests), page.requests
        replay = browser.open(links[0], (1000, 640))
        replay.wait_for("document.querySelector('canvas') !== null")
        assert replay.errors == []
        server.shutdown()
        server.server_close()
    finally:
        assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()[-2000:]
    reported = reported_claims(capsys, db, claims_file, tmp_path / "report")
    assert final == [v[0] for v in reported.values()]


def test_the_dashboard_serves_its_own_routes_only_and_follows_its_file(
    files, local_db, tmp_path, capsys
):
    import http.client
    import shutil

    from stickles.report.serve import make_server

    shown = tmp_path / "shown.db"
    shutil.copyfile(local_db, shown)
    other_file = tmp_path / "other.toml"
    other_file.write_text(
        f"base = '{files['exp']}'\nseeds = [5]\n[axes]\n'ga.mutation' = [0.15]\n"
    )
    other = tmp_path / "other.db"
    run_sweep(load_sweep(other_file), other, console=quiet())
    server = make_server(shown, port=0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    port = server.server_address[1]

    def ask(method, path):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        conn.request(method, path)
        reply = conn.getresponse()
        return reply.status, reply.read()

    def data():
        status, body = ask("GET", "/data.json")
        assert status == 200
        return json.loads(body)

    try:
        assert ask("GET", "/")[0] == 200
        assert data()["status"]["sweeps"][0]["runs"]["done"] == 8
        assert ask("GET", "/figure7.png")[1].startswith(b"\x89PNG")
        with open_store(shown) as store:
            run_id = store.runs()[0].run_id
        status, body = ask("GET", f"/replay/{run_id}/99")
        assert status == 404 and body.startswith(b"error: ") and b"\n" not in body
        assert f"run {run_id} has no generation 99 (written: 0..".encode() in body
        for path in (
            "/../shown.db",
            "/shown.db",
            "/replay/zz/0",
            "/replay/ab/0",
            "/%2e%2e/shown.db",
            "/data.json/../../x",
            "/figure7.png/x",
        ):
            assert ask("GET", path)[0] == 404, path
        for method in ("POST", "PUT", "DELETE"):
            assert ask(method, "/data.json")[0] == 501
        before = shown.read_bytes()
        assert shown.read_bytes() == before  # read-only
        (tmp_path / "swap").write_text("not a results file")
        os.replace(tmp_path / "swap", shown)
        assert "not a stickles run database" in data()["error"]
        shutil.copyfile(other, tmp_path / "swap")
        os.replace(tmp_path / "swap", shown)
        swapped = data()
        assert swapped["sweep"] == "other" and len(swapped["cells"]) == 1
        assert ask("GET", "/figure7.png")[1].startswith(b"\x89PNG")
    finally:
        server.shutdown()
        server.server_close()
    text = tmp_path / "text.db"
    text.write_text("hello")
    code, _, err = run_cli(capsys, "sweep", "serve", str(text), "--port", "0")
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "not a stickles run database" in err


def test_a_run_is_written_once_and_other_settings_are_refused(files, local_db):
    from stickles.results.store import Store
    from stickles.sweep.lockstep import make_shards, run_shard
    from stickles.sweep.store import write_slice

    sweep = load_sweep(files["sweep"])
    [shard] = make_shards(list(sweep.runs[:1]))
    result = run_shard(shard)
    plans = {sweep.runs[0].run_id: sweep.runs[0]}
    with Store(local_db) as s:
        assert write_slice(s, sweep.sweep_id, plans, result, {}, {}) == []
    assert len(contents(local_db)) == 8
    changed = files["folder"] / "changed.toml"
    changed.write_text(
        "name = 'tiny'\n" + files["sweep"].read_text().replace("seeds = 2", "seeds = 3")
    )
    with pytest.raises(StickleError, match="holds sweep 'tiny' with other settings"):
        run_sweep(load_sweep(changed), local_db, console=quiet())
    assert len(contents(local_db)) == 8


# -- reading results -----------------------------------------------------------


def test_status_report_show_and_record_read_a_sweep(files, local_db, capsys, tmp_path):
    code, out, _ = run_cli(capsys, "sweep", "status", str(local_db))
    assert code in (0, None)
    assert "8 runs: 8 done, 0 running, 0 left" in out and ": done;" in out
    report = tmp_path / "report"
    code, out, _ = run_cli(
        capsys, "sweep", "report", str(local_db), "--out", str(report)
    )
    assert code in (0, None) and "8 of 8 runs done" in out and "95%" in out
    with open_store(local_db) as s:  # each run records what ran it
        [prov] = {json.dumps(s.provenance(r.run_id)) for r in s.runs()}
    [(start, info)] = json.loads(prov)
    assert start == 0 and info["engine"] == "opencl" and info["build_options"]
    assert f"provenance of 8 runs:\n  software: stickles {info['stickles']}" in out
    assert f"  device: {info['device']} (" in out
    for png in ("figure7-best.png", "figure7-best-so-far.png", "summary.png"):
        assert (report / png).read_bytes().startswith(b"\x89PNG")
    with open(report / "cells.csv") as f:
        cells = list(csv.DictReader(f))
    assert len(cells) == 4 and {c["seeds"] for c in cells} == {"2"}
    assert {
        "controller.ns",
        "world",
        "last_best_mean",
        "last_best_ci95_low",
        "best_so_far_ci95_high",
        "half_gen_mean",
    } <= set(cells[0])
    with open(report / "generations.csv") as f:
        gens = list(csv.DictReader(f))
    assert len(gens) == 8 * 3 and {g["gen"] for g in gens} == {"0", "1", "2"}
    for stem in ("cells", "runs", "generations"):  # the Parquet twin of each CSV
        table = pq.read_table(report / f"{stem}.parquet").to_pylist()
        with open(report / f"{stem}.csv") as f:
            rows = list(csv.DictReader(f))
        assert len(table) == len(rows) > 0 and list(table[0]) == list(rows[0])
        for got, row in zip(table, rows, strict=True):
            for key, value in got.items():
                if isinstance(value, float):
                    assert float(row[key]) == value or (
                        np.isnan(value) and np.isnan(float(row[key]))
                    ), (stem, key)
                else:
                    assert str(value) == row[key], (stem, key)

    with open_store(local_db) as s:
        run = s.runs()[0]
        g1 = s.generations(run.run_id)[1]
    code, out, _ = run_cli(capsys, "show", str(local_db), "--run-id", run.run_id)
    assert code in (0, None) and "(3 of 3 generations)" in out
    with open_store(local_db) as s:
        png = write_plot(s, run.run_id, tmp_path / "run.png")
    assert png.read_bytes().startswith(b"\x89PNG")
    npz = tmp_path / "best.npz"
    code, out, _ = run_cli(
        capsys,
        "record",
        str(local_db),
        "--run-id",
        run.run_id,
        "--generation",
        "1",
        "--index",
        str(g1.best_index),
        "--out",
        str(npz),
    )
    assert code in (0, None) and "16 frames" in out
    with np.load(npz) as d:
        assert d["fitness"] == d["stored_fitness"] == g1.best
    other = (g1.best_index + 1) % 8
    code, _, err = run_cli(
        capsys,
        "record",
        str(local_db),
        "--run-id",
        run.run_id,
        "--generation",
        "1",
        "--index",
        str(other),
        "--out",
        str(npz),
    )
    assert code == 2 and "only the best genome" in err and len(err.splitlines()) == 1
    code, out, _ = run_cli(
        capsys,
        "record",
        str(local_db),
        "--run-id",
        run.run_id[:10],
        "--generation",
        "1",
        "--index",
        "best",
        "--out",
        str(npz),
    )
    assert code in (0, None) and "16 frames" in out
    with np.load(npz) as d:
        assert d["fitness"] == g1.best
        assert json.loads(str(d["run"]))["index"] == g1.best_index
    page = tmp_path / "replay.html"
    code, out, err = run_cli(
        capsys,
        "replay",
        str(local_db),
        "--run-id",
        run.run_id[:10],
        "--generation",
        "all",
        "--together",
        "--out",
        str(page),
    )
    assert code in (0, None) and "warning" not in out, err
    data = replay_data(page)
    (scene,) = data["scenes"]
    assert (scene["n"], scene["ids"], scene["id_prefix"]) == (3, [0, 1, 2], "gen ")
    with open_store(local_db) as s:
        bests = [g.best for g in s.generations(run.run_id)]
    assert scene["scores"] == bests
    code, out, err = run_cli(
        capsys,
        "replay",
        str(local_db),
        "--run-id",
        run.run_id[:10],
        "--generation",
        "0,last",
        "--out",
        str(page),
    )
    assert code in (0, None), err
    scenes = replay_data(page)["scenes"]
    assert [(sc["generation"], sc["n"]) for sc in scenes] == [(0, 1), (2, 1)]
    code, _, err = run_cli(capsys, "replay", str(local_db), "--out", str(page))
    assert code == 2 and len(err.splitlines()) == 1
    assert "holds 8 runs" in err and f"stickles show {local_db}" in err
    code, out, _ = run_cli(
        capsys, "plot", str(local_db), "--out", str(tmp_path / "all.png")
    )
    assert code in (0, None) and "8 runs as 4 lines" in out


def test_export_and_dataframes_read_every_table_as_stored(
    files, local_db, capsys, tmp_path
):
    pandas = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    from stickles import evolve as driver
    from stickles.report import results

    for table in ("runs", "generations", "cells"):
        for suffix in ("csv", "parquet"):
            out = tmp_path / f"{table}.{suffix}"
            code, said, _ = run_cli(
                capsys, "export", str(local_db), "--table", table, "--out", str(out)
            )
            assert code in (0, None) and f"wrote {out}" in said
        frame = getattr(results, table)(local_db)
        from_csv = pandas.read_csv(tmp_path / f"{table}.csv")
        from_parquet = pandas.read_parquet(tmp_path / f"{table}.parquet")
        assert list(from_csv.columns) == list(frame.columns)
        pandas.testing.assert_frame_equal(from_parquet, frame)
    runs, gens = results.runs(local_db), results.generations(local_db)
    assert len(runs) == 8 and set(runs["status"]) == {"done"}
    assert {"controller.ns", "world", "seed", "last_best"} <= set(runs.columns)
    with open_store(local_db) as s:
        for r in s.runs():
            mine = gens[gens["run_id"] == r.run_id]
            stored = s.generations(r.run_id)
            assert list(mine["best"]) == [g.best for g in stored]
            assert list(mine["best_index"]) == [g.best_index for g in stored]
            row = runs[runs["run_id"] == r.run_id].iloc[0]
            assert row["best_so_far"] == max(g.best for g in stored)
            cell = json.loads(
                s.db.execute(
                    "SELECT cell FROM sweep_runs WHERE run_id = ?", (r.run_id,)
                ).fetchone()[0]
            )
            assert row["controller.ns"] == cell["controller.ns"]
    cells = results.cells(local_db)
    assert len(cells) == 4 and set(cells["seeds"]) == {2}
    # a single run's folder: runs and generations, no cells
    folder = tmp_path / "alone"
    driver.evolve(load_sweep(files["sweep"]).runs[0].setup, folder, quiet())
    assert len(results.generations(folder / "run.db")) == 3
    out = str(tmp_path / "a.csv")
    code, _, err = run_cli(
        capsys, "export", str(folder), "--table", "runs", "--out", out
    )
    assert code in (0, None) and len(pandas.read_csv(tmp_path / "a.csv")) == 1
    for args, needle in (
        (["--table", "cells", "--out", "c.csv"], "holds no sweep, so no cells"),
        (
            ["--table", "gens", "--out", "c.csv"],
            "unknown table 'gens': use one of runs, generations, cells",
        ),
        (
            ["--table", "runs", "--out", "c.txt"],
            "give a name ending in .csv or .parquet",
        ),
    ):
        code, _, err = run_cli(capsys, "export", str(folder), *args)
        assert code == 2 and len(err.strip().splitlines()) == 1 and needle in err


def test_the_docs_dataframe_example_runs_on_a_sweeps_file(local_db):
    pytest.importorskip("pandas")
    from pathlib import Path

    page = Path(__file__).parents[1] / "docs" / "sweeps.md"
    text = page.read_text(encoding="utf-8")
    blocks = [b.split("```")[0] for b in text.split("```python\n")[1:]]
    [example] = [b for b in blocks if "results.runs(" in b]
    names: dict = {}
    exec(
        compile(example.replace("runs/paper.db", str(local_db)), "README", "exec"),
        names,
    )
    assert len(names["runs"]) == 8 and len(names["gens"]) == 24
    assert len(names["cells"]) == 4


def replay_data(page) -> dict:
    """The JSON data of a replay page."""
    text = page.read_text(encoding="utf-8")
    start = text.index('<script type="application/json"')
    start = text.index(">", start) + 1
    return json.loads(text[start : text.index("</script>", start)])


# -- a Dask cluster on loopback ---------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        preload=["stickles.sweep.preload"],
    ) as c:
        yield c


def test_a_cluster_sweep_equals_the_local_one(files, local_db, cluster, tmp_path):
    """Slices of one generation: each shard continues from the checkpoints
    its last slice sent back, written as each comes."""
    db = tmp_path / "cluster.db"
    written = []
    out = run_sweep(
        load_sweep(files["sweep"]),
        db,
        shard_runs=2,
        scheduler=cluster.scheduler_address,
        console=quiet(),
        on_generation=lambda run_id, gen, stats: written.append((run_id, gen)),
        slice_seconds=0.0,
    )
    assert (out.written, out.shards) == (8, 4)
    assert sorted(written) == sorted({(r, g) for r, g in written})  # each once
    assert len(written) == 8 * 3
    assert contents(db) == contents(local_db)
    with open_store(db) as s:
        workers = {w for (w,) in s.db.execute("SELECT worker FROM sweep_runs")}
    assert all(w.startswith("tcp://127.0.0.1:") for w in workers)


def test_a_worker_killed_mid_shard_costs_no_run(
    files, local_db, cluster, tmp_path, monkeypatch
):
    from stickles.sweep import dask as sweep_dask

    gate = tmp_path / "gate"
    gate.mkdir()

    def gated(spec):
        """The first shard to start waits to be killed; the rest, and its
        retry, run as usual (this function travels by value to the workers)."""
        import os
        import time

        from stickles.sweep.dask import shard_task

        try:
            os.close(os.open(gate / "claimed", os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            return shard_task(spec)
        (gate / "pid.tmp").write_text(str(os.getpid()))
        os.rename(gate / "pid.tmp", gate / "pid")
        while True:
            time.sleep(0.05)

    killed = []

    def killer():
        deadline = time.monotonic() + 60
        while not (gate / "pid").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        pid = int((gate / "pid").read_text())
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    monkeypatch.setattr(sweep_dask, "shard_task", gated)
    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    db = tmp_path / "killed.db"
    out = run_sweep(
        load_sweep(files["sweep"]),
        db,
        shard_runs=3,
        scheduler=cluster.scheduler_address,
        console=quiet(),
    )
    thread.join(timeout=5)
    assert killed and out.written == 8 and out.shards == 3
    assert contents(db) == contents(local_db)


def test_on_a_cluster_only_the_shards_a_worker_runs_are_running(
    files, local_db, cluster, tmp_path, monkeypatch
):
    """Four shards on two one-thread workers: while the first two wait, the
    file has their 4 runs running and the other 4 left."""
    from stickles.report.status import status_of
    from stickles.sweep import dask as sweep_dask

    gate = tmp_path / "gate"
    gate.mkdir()

    def gated(spec):
        import time

        from distributed import get_worker

        from stickles.sweep.dask import STARTED, shard_task

        get_worker().log_event(STARTED, spec.shard_id)
        (gate / spec.shard_id).touch()
        while not (gate / "go").exists():
            time.sleep(0.02)
        return shard_task(spec)

    seen = []

    def look():
        deadline = time.monotonic() + 60
        while len(list(gate.iterdir())) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        while time.monotonic() < deadline:
            try:
                [sweep] = status_of(db)["sweeps"]
            except (StickleError, ValueError):
                continue
            if sweep["runs"]["running"] == 4:
                seen.append(sweep["runs"])
                break
            time.sleep(0.05)
        (gate / "go").touch()

    monkeypatch.setattr(sweep_dask, "shard_task", gated)
    db = tmp_path / "honest.db"
    thread = threading.Thread(target=look, daemon=True)
    thread.start()
    run_sweep(
        load_sweep(files["sweep"]),
        db,
        shard_runs=2,
        scheduler=cluster.scheduler_address,
        console=quiet(),
    )
    thread.join(timeout=5)
    assert seen == [{"total": 8, "done": 0, "running": 4, "interrupted": 0, "left": 4}]
    assert contents(db) == contents(local_db)


def test_a_killed_client_loses_only_the_slices_in_flight(
    files, local_db, cluster, tmp_path
):
    db = tmp_path / "client.db"
    kill_mid_sweep(
        files["sweep"],
        db,
        1,
        shard_runs=2,
        scheduler=cluster.scheduler_address,
        slice_seconds=0.0,
    )
    with open_store(db) as s:
        gens = [len(s.generations(r.run_id)) for r in s.runs()]
    assert 2 in gens and max(gens) <= 3
    redone = []
    run_sweep(
        load_sweep(files["sweep"]),
        db,
        scheduler=cluster.scheduler_address,
        console=quiet(),
        on_generation=lambda run_id, gen, stats: redone.append(gen),
    )
    assert len(redone) == 8 * 3 - sum(gens)


def test_a_stickles_worker_evaluates_shards_as_the_local_sweep_does(
    files, local_db, tmp_path
):
    """`stickles worker` joins a loopback scheduler once its kernel is built,
    evaluates every shard of a sweep to the local sweep's bits, and stops on
    Ctrl-C with one line."""
    import subprocess
    import sys

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=0, host="127.0.0.1", dashboard_address=None
    ) as scheduler:
        address = scheduler.scheduler_address
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "stickles",
                "worker",
                "--scheduler",
                address,
                "--name",
                "w1",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            first = proc.stdout.readline()
            assert first.startswith("kernel ready on ") and first.rstrip().endswith(
                f"; joining {address}"
            ), first + proc.stderr.read()
            client = distributed.Client(address)
            client.wait_for_workers(1, timeout=60)
            [(worker, info)] = client.scheduler_info()["workers"].items()
            client.close()
            assert info["name"] == "w1"
            db = tmp_path / "worker.db"
            out = run_sweep(
                load_sweep(files["sweep"]),
                db,
                shard_runs=4,
                scheduler=address,
                console=quiet(),
            )
        finally:
            proc.send_signal(signal.SIGINT)
            rest, err = proc.communicate(timeout=60)
    assert (out.written, out.shards) == (8, 2)
    assert contents(db) == contents(local_db)
    with open_store(db) as s:
        workers = {w for (w,) in s.db.execute("SELECT worker FROM sweep_runs")}
    assert workers == {worker}
    assert proc.returncode == 130 and rest.strip() == "worker stopped", err


def test_an_interrupted_sweep_of_es_runs_resumes_to_the_uninterrupted_bits(
    files, capsys, tmp_path, monkeypatch
):
    """CMA-ES and OpenAI-ES runs, Ctrl-C at the first write of the third of
    four one-run shards (however many slices the first two took): the next
    `sweep run` finishes the file to the bits of the same sweep run without a
    break."""
    sweep = tmp_path / "es.toml"
    sweep.write_text(
        f"base = '{files['exp']}'\nseeds = 2\n[axes]\n"
        "strategy = ['cma-es', 'openai-es']\n"
    )
    whole = tmp_path / "whole.db"
    run_sweep(load_sweep(sweep), whole, shard_runs=1, console=quiet())
    real, shards = sweep_driver.write_slice, []

    def interrupting(store, sweep_id, plans, shard, *rest):
        if shard.shard_id not in shards:
            shards.append(shard.shard_id)
        if len(shards) == 3:
            raise KeyboardInterrupt
        return real(store, sweep_id, plans, shard, *rest)

    db = tmp_path / "cut.db"
    args = ("sweep", "run", str(sweep), "--db", str(db), "--shard-runs", "1")
    monkeypatch.setattr(sweep_driver, "write_slice", interrupting)
    code, _, _ = run_cli(capsys, *args)
    assert code == 130
    with open_store(db) as s:
        statuses = sorted(r.status for r in s.runs())
    assert statuses == ["done", "done", "interrupted"]  # shard 4 not started
    monkeypatch.setattr(sweep_driver, "write_slice", real)
    code, _, err = run_cli(capsys, *args)
    assert code in (None, 0), err
    assert contents(db) == contents(whole)


def test_a_second_sweep_run_on_one_file_is_refused_and_the_first_unharmed(
    files, local_db, capsys, tmp_path
):
    """Two `sweep run`s into one file: while the first holds it (stopped
    just after it took the file), the second fails at once with one line
    naming the first's process, and writes nothing; the first, let go,
    finishes to the uninterrupted sweep's bits."""
    import socket
    import subprocess
    import sys

    from helpers import one_error

    db = tmp_path / "both.db"
    sweep = str(files["sweep"])
    first = subprocess.Popen(
        [sys.executable, "-m", "stickles", "sweep", "run", sweep, "--db", str(db)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = first.stdout.readline()  # printed once it holds the file
        first.send_signal(signal.SIGSTOP)
        assert "8 runs, 0 done, 8 to run into" in line, line + first.stderr.read()
        with open_store(db) as s:
            before = [(r.run_id, r.status) for r in s.runs()]
        code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", str(db))
        one_error(
            code,
            err,
            f"{db} is being written by pid {first.pid} on host {socket.gethostname()}",
        )
        with open_store(db) as s:
            assert [(r.run_id, r.status) for r in s.runs()] == before
    finally:
        first.send_signal(signal.SIGCONT)
        _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    assert contents(db) == contents(local_db)


def test_cluster_errors_are_one_line(files, tmp_path, monkeypatch, capsys):
    import sys

    pytest.importorskip("distributed")
    from stickles.sweep import dask as sweep_dask

    sweep = str(files["sweep"])
    monkeypatch.setattr(sweep_dask, "CONNECT_TIMEOUT", 1)
    code, _, err = run_cli(
        capsys,
        "sweep",
        "run",
        sweep,
        "--db",
        str(tmp_path / "a.db"),
        "--scheduler",
        "tcp://127.0.0.1:9",
    )
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err
    code, _, err = run_cli(capsys, "worker", "--scheduler", "tcp://127.0.0.1:9")
    assert code == 2
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith("error: cannot reach the Dask scheduler at tcp://127.0.0.1:9")
    )
    monkeypatch.setitem(sys.modules, "distributed", None)
    code, _, err = run_cli(
        capsys,
        "sweep",
        "run",
        sweep,
        "--db",
        str(tmp_path / "b.db"),
        "--scheduler",
        "tcp://x:8786",
    )
    assert code == 2 and "pip install 'stickles[sweep]'" in err
    code, _, err = run_cli(
        capsys,
        "sweep",
        "run",
        sweep,
        "--db",
        str(tmp_path / "c.db"),
        "--scheduler",
        "tcp://x:8786",
        "--device",
        "0:0",
    )
    assert code == 2 and "--device is for a local sweep" in err


def test_a_world_axis_replaces_one_field_of_each_cells_world(tmp_path):
    """`world.KEY` axes vary the physics without world files; the world a cell
    names keeps its other fields, and a bad key or value is one line."""
    path = tmp_path / "speeds.toml"
    path.write_text(
        'base = "paper"\nframes = 30\n[axes]\n'
        '"world.max_joint_speed" = [0, 2.5]\nworld = ["rotating", "torso-locked"]\n'
    )
    sweep = load_sweep(path)
    worlds = [(r.cell, r.setup.world) for r in sweep.runs]
    assert [(w.name, w.max_joint_speed, w.rotation) for _, w in worlds] == [
        ("rotating", 0.0, True),
        ("torso-locked", 0.0, False),
        ("rotating", 2.5, True),
        ("torso-locked", 2.5, False),
    ]
    assert all(w.frames == 30 for _, w in worlds)
    for axis, value, message in (
        ("world.speed", "[1]", "unknown world key 'speed'"),
        ("world.max_joint_speed", "[-1]", "max_joint_speed"),
        ("world.fps", '["fast"]', "fps"),
    ):
        path.write_text(f'base = "paper"\n[axes]\n"{axis}" = {value}\n')
        with pytest.raises(StickleError, match=message):
            load_sweep(path)
