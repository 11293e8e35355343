"""Sweeps: files and grids, lockstep against a lone evolve, the store, resume
after Ctrl-C, a Dask cluster on loopback (a worker killed mid-shard), reports."""

import csv
import json
import os
import signal
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import quiet

from stickles.cli import main
from stickles.errors import StickleError
from stickles.evolve import write_plot
from stickles.stats import Interval, holm, interval
from stickles.store import open_store
from stickles.sweep import store as sweep_store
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
    assert (i.mean, i.low, i.high) == pytest.approx((2.0, 2.0 - 12.7062, 2.0
                                                     + 12.7062), abs=1e-4)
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
    """Ctrl-C while the second shard's runs are written: the shard's
    transaction takes back the run it had written, so its runs are all
    'interrupted' and the next call finishes them."""
    real, written = sweep_store._write_run, []

    def interrupting(*args):
        if len(written) == 4:  # the second of shard 2's 3 runs
            raise KeyboardInterrupt
        written.append(real(*args))
        return written[-1]

    db = str(tmp_path / "cut.db")
    sweep = str(files["sweep"])
    monkeypatch.setattr(sweep_store, "_write_run", interrupting)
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
    monkeypatch.setattr(sweep_store, "_write_run", real)
    code, out, _ = run_cli(
        capsys, "sweep", "run", sweep, "--db", db, "--shard-runs", "3"
    )
    assert code in (0, None) and "5 runs written" in out and "3 were done" in out
    assert contents(db) == contents(local_db)
    code, out, _ = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    assert "8 runs, 8 done, 0 to run" in out and "0 runs written" in out
    assert contents(db) == contents(local_db)


def test_a_run_is_written_once_and_other_settings_are_refused(files, local_db):
    from stickles.store import Store
    from stickles.sweep.lockstep import make_shards, run_shard
    from stickles.sweep.store import write_runs

    sweep = load_sweep(files["sweep"])
    [shard] = make_shards(list(sweep.runs[:1]))
    result = run_shard(shard)
    with Store(local_db) as s:
        assert write_runs(s, sweep.sweep_id, [sweep.runs[0]], result) == 0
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
                        np.isnan(value) and np.isnan(float(row[key]))), (stem, key)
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
        capsys, "record", str(local_db), "--run-id", run.run_id[:10],
        "--generation", "1", "--index", "best", "--out", str(npz),
    )  # fmt: skip
    assert code in (0, None) and "16 frames" in out
    with np.load(npz) as d:
        assert d["fitness"] == g1.best
        assert json.loads(str(d["run"]))["index"] == g1.best_index
    page = tmp_path / "replay.html"
    code, out, err = run_cli(
        capsys, "replay", str(local_db), "--run-id", run.run_id[:10],
        "--generation", "all", "--together", "--out", str(page),
    )  # fmt: skip
    assert code in (0, None) and "warning" not in out, err
    data = replay_data(page)
    (scene,) = data["scenes"]
    assert (scene["n"], scene["ids"], scene["id_prefix"]) == (3, [0, 1, 2], "gen ")
    with open_store(local_db) as s:
        bests = [g.best for g in s.generations(run.run_id)]
    assert scene["scores"] == bests
    code, out, err = run_cli(
        capsys, "replay", str(local_db), "--run-id", run.run_id[:10],
        "--generation", "0,last", "--out", str(page),
    )  # fmt: skip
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
    db = tmp_path / "cluster.db"
    out = run_sweep(
        load_sweep(files["sweep"]),
        db,
        shard_runs=2,
        scheduler=cluster.scheduler_address,
        console=quiet(),
    )
    assert (out.written, out.shards) == (8, 4)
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
            [sys.executable, "-m", "stickles", "worker", "--scheduler", address,
             "--name", "w1"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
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
            out = run_sweep(load_sweep(files["sweep"]), db, shard_runs=4,
                            scheduler=address, console=quiet())  # fmt: skip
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
    """CMA-ES and OpenAI-ES runs, Ctrl-C as the third of four shards is
    written: the next `sweep run` finishes the file to the bits of the same
    sweep run without a break."""
    sweep = tmp_path / "es.toml"
    sweep.write_text(
        f"base = '{files['exp']}'\nseeds = 2\n[axes]\n"
        "strategy = ['cma-es', 'openai-es']\n"
    )
    whole = tmp_path / "whole.db"
    run_sweep(load_sweep(sweep), whole, shard_runs=1, console=quiet())
    real, written = sweep_store._write_run, []

    def interrupting(*args):
        if len(written) == 2:
            raise KeyboardInterrupt
        written.append(real(*args))
        return written[-1]

    db = tmp_path / "cut.db"
    args = ("sweep", "run", str(sweep), "--db", str(db), "--shard-runs", "1")
    monkeypatch.setattr(sweep_store, "_write_run", interrupting)
    code, _, _ = run_cli(capsys, *args)
    assert code == 130
    with open_store(db) as s:
        statuses = sorted(r.status for r in s.runs())
    assert statuses == ["done", "done", "interrupted"]  # shard 4 not started
    monkeypatch.setattr(sweep_store, "_write_run", real)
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
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        line = first.stdout.readline()  # printed once it holds the file
        first.send_signal(signal.SIGSTOP)
        assert "8 runs, 0 done, 8 to run into" in line, line + first.stderr.read()
        with open_store(db) as s:
            before = [(r.run_id, r.status) for r in s.runs()]
        code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", str(db))
        one_error(code, err, f"{db} is being written by pid {first.pid} on host "
                  f"{socket.gethostname()}")  # fmt: skip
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
