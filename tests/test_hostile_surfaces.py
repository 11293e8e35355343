"""The newer surfaces given what a user, a stale browser tab or a damaged
file gives them: every route of the live page answers every kind of results
file (damaged, of a future schema, empty, replaced while it is served) with
an HTTP status and a one-line body, never a dropped connection; and the
options of `sweep serve`, `sweep status`, `sweep run` (and its dry run),
`worker`, `show --heatmap` and `replay --elite` are one `error:` line each,
quickly, with the file untouched."""

import http.client
import itertools
import json
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from helpers import one_error, quiet, run_cli
from test_hostile_files import DAMAGE, HOST, sha

from stickles.errors import StickleError
from stickles.ranges import typed_whole
from stickles.report import serve
from stickles.results.schema import SCHEMA_VERSION
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import load_sweep

SWEEP = """seeds = [3]
generations = 2
frames = 12

[base]
engine = "numpy"
controller = { ns = 2 }
qd = { batch_size = 2, emitters = 2 }
ga = { initial_population = 8, top_k = 2 }

[axes]
strategy = ["map-elites", "paper"]
"""
RUN_TABLES = (  # every table with a run_id column, children first
    "elites",
    "archive_stats",
    "sweep_runs",
    "populations",
    "best_genomes",
    "checkpoints",
    "provenance",
    "generations",
    "runs",
)
UNREADABLE = ("future-schema", "empty", "text", "truncated", "missing")
UNREAD = ("population-short", "shape-damaged")  # no route reads a population


def _copy(src: Path, dst: Path, *sql: tuple[str, tuple]) -> Path:
    shutil.copyfile(src, dst)
    with sqlite3.connect(dst) as c:
        for statement, args in sql:
            c.execute(statement, args)
    c.close()
    return dst


@pytest.fixture(scope="module")
def sweep_files(tmp_path_factory):
    """A finished sweep of a MAP-Elites run and a paper run (2 generations
    of 12 frames), its sweep file, and damaged or odd copies of its results
    file by name (None: no file there); needles: what each damage's line
    says."""
    root = tmp_path_factory.mktemp("hostile-surfaces")
    toml = root / "s.toml"
    toml.write_text(SWEEP)
    good = root / "good.db"
    run_sweep(load_sweep(toml), good, console=quiet())
    with sqlite3.connect(good) as c:
        ids = dict(
            c.execute("SELECT json_extract(cell, '$.strategy'), run_id FROM sweep_runs")
        )
    c.close()
    qd, paper = ids["map-elites"], ids["paper"]
    files: dict[str, Path | None] = {"good": good}
    files["no-archive"] = _copy(
        good,
        root / "no-archive.db",
        ("DELETE FROM elites", ()),
        ("DELETE FROM archive_stats", ()),
    )
    files["no-qd-run"] = _copy(
        good,
        root / "no-qd-run.db",
        *((f"DELETE FROM {t} WHERE run_id = ?", (qd,)) for t in RUN_TABLES),
    )
    needles = {}
    for case, (sql, needle) in DAMAGE.items():  # the hostile-file table's
        files[case] = _copy(good, root / f"{case}.db", (sql, (paper,)))
        needles[case] = needle
    files["elite-beyond-grid"] = _copy(
        good, root / "beyond.db", ("UPDATE elites SET cell = cell + 5000", ())
    )
    needles["elite-beyond-grid"] = "cell 5000 lies beyond the run's grid of 400 cells"
    needles["spec"] = "its stored sweep specification is damaged"
    files["spec"] = _copy(good, root / "spec.db", ("UPDATE sweeps SET spec = '{'", ()))
    files["future-schema"] = _copy(
        good, root / "future.db", (f"PRAGMA user_version = {SCHEMA_VERSION + 1}", ())
    )
    (root / "empty.db").touch()
    (root / "text.db").write_text("my notes\n")
    whole = good.read_bytes()
    (root / "truncated.db").write_bytes(whole[: len(whole) // 2])
    for name in ("empty", "text", "truncated"):
        files[name] = root / f"{name}.db"
    files["missing"] = None
    return {
        "root": root,
        "toml": toml,
        "files": files,
        "needles": needles,
        "qd": qd,
        "paper": paper,
        "hashes": {k: sha(p) for k, p in files.items() if p is not None},
    }


# -- the live page: every route, every kind of file ---------------------------


def route_paths(qd: str, paper: str) -> dict[str, bool]:
    """Every route of serve.ROUTES with each of its fields filled in every
    way below: path -> whether a good file shows it (every field names
    something there)."""
    fields = {
        "n": {"0": True, "9": False},
        "run": {qd: True, paper: True, "ab": False},
        "qdrun": {qd: True, paper: False, "ab": False},
        "gen": {"1": True, "99": False},
    }
    out = {}
    for route in serve.ROUTES:
        names = re.findall(r"\{(\w+)\}", route)
        for values in itertools.product(*(fields[n].items() for n in names)):
            path = route.format(
                **{n: v for n, (v, _) in zip(names, values, strict=True)}
            )
            assert serve.PATTERNS[route].fullmatch(path), path
            out[path] = all(ok for _, ok in values)
    return out


@pytest.fixture(scope="module")
def page(sweep_files):
    """The page server, in this process on a free port, of `served.db` (a
    copy of the good file, replaced by the tests)."""
    served = sweep_files["root"] / "served.db"
    shutil.copyfile(sweep_files["files"]["good"], served)
    server = serve.make_server(served, port=0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield {"served": served, "port": server.server_address[1]}
    server.shutdown()
    server.server_close()


def ask(port: int, path: str, method: str = "GET") -> tuple[int, str, bytes]:
    """(status, content type, body): an answer, or the test fails (a
    dropped connection raises)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    try:
        conn.request(method, path)
        reply = conn.getresponse()
        return reply.status, reply.getheader("Content-Type"), reply.read()
    finally:
        conn.close()


def put_in_place(files: dict, name: str, served: Path) -> None:
    """Replace the served file by `name`'s copy, as `mv` would."""
    if files[name] is None:
        served.unlink(missing_ok=True)
        return
    swap = served.with_name("swap.db")
    shutil.copyfile(files[name], swap)
    os.replace(swap, served)


def check_answer(path: str, status: int, kind: str, body: bytes) -> str | None:
    """Assert an answer is one the page documents; returns its error line
    (a 404's body, or a JSON answer's error), if any."""
    assert status in (200, 204, 404), (path, status, body[:300])
    if status == 404:
        assert kind == serve.TEXT and b"\n" not in body, (path, body)
        assert body.startswith(b"error: "), (path, body)
        return body.decode()[len("error: ") :]
    if path.endswith(".json"):
        assert kind == serve.JSON, path
        error = json.loads(body).get("error")  # the page's data says its own
        assert error is None or "\n" not in error
        return error
    if path.endswith(".png"):
        assert kind == serve.PNG and body.startswith(b"\x89PNG"), path
    elif status == 200:
        assert kind == serve.HTML and body.startswith(b"<!DOCTYPE html>"), path
    return None


def test_every_route_answers_every_kind_of_file(sweep_files, page, capsys):
    files, served = sweep_files["files"], page["served"]
    paths = route_paths(sweep_files["qd"], sweep_files["paper"])
    for name in files:  # each put in place of the one being served
        put_in_place(files, name, served)
        errors = {}
        for path, shown in paths.items():
            status, kind, body = ask(page["port"], path)
            error = check_answer(path, status, kind, body)
            if error is not None:
                errors[path] = error
            if name in ("good", *UNREAD):
                assert (status != 404) == shown, (name, path, status, body)
        if name in UNREADABLE:  # one reason, the file's, on every route
            reasons = set(errors.values())
            assert len(reasons) == 1 and str(served) in reasons.pop(), name
            assert len(errors) == len(paths) - 2, name  # all but / and the icon
        if name in sweep_files["needles"] and name not in UNREAD:
            # the damage is said, by every route that reads it
            said = [e for e in errors.values() if sweep_files["needles"][name] in e]
            assert said and all(str(served) in e for e in said), (name, errors)
        if name in ("no-archive", "no-qd-run"):
            assert "no finished quality-diversity run" in errors["/qd.png"]
        if files[name] is not None:
            assert sha(served) == sweep_files["hashes"][name], name  # read-only
    for path in ("/nowhere", "/archive/x.png", "/replay/AB/1", "/data.json/"):
        assert ask(page["port"], path) == (
            404,
            serve.TEXT,
            f"error: no such page: {path}".encode(),
        )
    assert capsys.readouterr().err == ""  # nothing failed in the server


def test_head_answers_as_get_without_a_body(sweep_files, page):
    put_in_place(sweep_files["files"], "good", page["served"])
    for path in route_paths(sweep_files["qd"], sweep_files["paper"]):
        status, _, body = ask(page["port"], path, "HEAD")
        assert body == b"" and status == ask(page["port"], path)[0], path


def test_a_file_replaced_while_it_is_served_is_answered_throughout(
    sweep_files, page, capsys
):
    files, served = sweep_files["files"], page["served"]
    paths = list(route_paths(sweep_files["qd"], sweep_files["paper"]))
    stop = threading.Event()

    def flip() -> None:
        for name in itertools.cycle(["good", "score-not-a-number", "empty", "good"]):
            if stop.is_set():
                return
            put_in_place(files, name, served)
            time.sleep(0.01)

    flipper = threading.Thread(target=flip)
    flipper.start()
    seen = set()  # whether data.json said an error, by its answers
    try:
        for _ in range(50):
            for path in paths:
                error = check_answer(path, *ask(page["port"], path))
                if path == "/data.json":
                    seen.add(error is None)
            if len(seen) == 2:
                break
    finally:
        stop.set()
        flipper.join()
    assert seen == {True, False}  # it answered the good file and the others
    assert capsys.readouterr().err == ""


def test_a_failure_of_its_own_is_a_500_with_one_line_also_on_stderr(
    sweep_files, page, capsys, monkeypatch
):
    put_in_place(sweep_files["files"], "good", page["served"])

    def broken(self, *args, **kwargs):
        raise RuntimeError("first line\nsecond line")

    monkeypatch.setattr(serve.Dashboard, "figure", broken)
    status, kind, body = ask(page["port"], "/figure7.png")
    line = "error: /figure7.png: RuntimeError: first line second line"
    assert (status, kind, body) == (500, serve.TEXT, line.encode())
    assert capsys.readouterr().err == line + "\n"
    assert ask(page["port"], "/data.json")[0] == 200  # and it goes on


@pytest.mark.parametrize("name", [*UNREADABLE, "spec"])
def test_serving_an_unreadable_file_is_refused_in_one_line(sweep_files, capsys, name):
    path = sweep_files["files"][name] or sweep_files["root"] / "nowhere.db"
    with pytest.raises(StickleError) as why:
        serve.make_server(path, port=0)
    code, _, err = run_cli(capsys, "sweep", "serve", path, "--port", "0")
    assert one_error(code, err, str(path)) == f"error: {why.value}"


# -- options: one line each, quickly, the file untouched -----------------------


def refused(capsys, args: list, file: Path, *needles: str, seconds: float = 10):
    """Run `stickles ARGS`: one `error:` line holding every needle, within
    `seconds`, `file` unchanged; returns the line."""
    before = sha(file)
    start = time.monotonic()
    code, _, err = run_cli(capsys, *args)
    assert time.monotonic() - start < seconds, args
    line = one_error(code, err, *needles)
    assert sha(file) == before, args
    return line


@pytest.mark.parametrize(
    "options, needles",
    [
        (["--port", "70000"], ["--port", "70000"]),
        (["--port", "65536"], ["--port", "65536"]),
        (["--port", "-1"], ["--port", "-1"]),
        (["--host", "0.0.0.0"], ["--host '0.0.0.0'", "--allow-remote"]),
        (["--host", "::"], ["--host '::'", "--allow-remote"]),
        (["--host", "example.org"], ["--host 'example.org'", "--allow-remote"]),
    ],
)
def test_serve_refuses_a_port_out_of_range_and_a_remote_host_unasked(
    sweep_files, capsys, options, needles
):
    good = sweep_files["files"]["good"]
    refused(capsys, ["sweep", "serve", good, *options], good, *needles)


def test_a_remote_host_is_served_when_asked_and_loopback_needs_no_asking(
    sweep_files,
):
    server = serve.make_server(
        sweep_files["files"]["good"], "0.0.0.0", 0, allow_remote=True
    )
    try:
        assert server.server_address[0] == "0.0.0.0"
    finally:
        server.server_close()
    for host in ("127.0.0.1", "127.8.0.1", "localhost", "LOCALHOST", "::1"):
        assert serve.is_loopback(host), host
    for host in ("0.0.0.0", "::", "10.0.0.5", "localhost.example.org", ""):
        assert not serve.is_loopback(host), host


@pytest.mark.parametrize("every", ["inf", "-inf", "nan", "1e999", "0", "-1"])
def test_status_watch_every_is_a_finite_number_of_seconds(sweep_files, capsys, every):
    good = sweep_files["files"]["good"]
    args = ["sweep", "status", good, "--watch", "--every", every]
    refused(capsys, args, good, "--every", seconds=5)


@pytest.mark.parametrize(
    "options, needles",
    [
        (["--shard-runs", "-2"], ["--shard-runs", "-2"]),
        (["--shard-runs", "0"], ["--shard-runs", "0"]),
        (["--db", "{tmp}/s.txt"], ["--db", "s.txt"]),
        (["--scheduler", ""], ["--scheduler is empty"]),
        (["--scheduler", "not an address"], ["'not an address' is not a scheduler"]),
        (["--scheduler", "foo://bar"], ["'foo://bar' is not a scheduler's address"]),
        (["--scheduler", "tcp://h:70000"], ["the port must be in 1 .. 65535"]),
        (["--scheduler", "tcp://[zz]:1"], ["is not a scheduler's address"]),
        (["--scheduler", "tcp://h:1", "--device", "0:0"], ["--device is for a local"]),
    ],
)
def test_a_dry_run_refuses_exactly_what_the_run_refuses(
    sweep_files, tmp_path, capsys, options, needles
):
    """The same line, with or without --dry-run, before a client, a worker
    or the results file is made."""
    options = [o.replace("{tmp}", str(tmp_path)) for o in options]
    db = ["--db", tmp_path / "s.db"] if "--db" not in options else []
    args = ["sweep", "run", sweep_files["toml"], *db, *options]
    toml = sweep_files["toml"]
    run = refused(capsys, args, toml, *needles, seconds=5)
    assert refused(capsys, [*args, "--dry-run"], toml, seconds=5) == run
    assert list(tmp_path.iterdir()) == []


def test_a_dry_run_plans_what_the_run_accepts(sweep_files, tmp_path, capsys):
    args = ["sweep", "run", sweep_files["toml"], "--db", tmp_path / "s.db"]
    code, out, err = run_cli(capsys, *args, "--shard-runs", "1", "--dry-run")
    assert code == 0 and "2 runs (0 done, 2 to run) in 2 shards" in out, out + err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "address, needle",
    [
        ("", "--scheduler is empty"),
        ("not an address", "is not a scheduler's address"),
        ("foo://bar", "is not a scheduler's address"),
        ("tcp://127.0.0.1:0", "the port must be in 1 .. 65535"),
    ],
)
def test_a_worker_refuses_a_malformed_address_before_starting(
    capsys, tmp_path, address, needle
):
    (tmp_path / "nothing").touch()
    args = ["worker", "--scheduler", address]
    refused(capsys, args, tmp_path / "nothing", needle, seconds=5)


PATIENCE = 2  # s: CONNECT_TIMEOUT for the unreachable scheduler below
SHORT_TIMEOUT = (
    "import sys; import stickles.sweep.dask as d; d.CONNECT_TIMEOUT = "
    f"{PATIENCE}; from stickles.cli import main; main(sys.argv[1:])"
)


def test_an_unreachable_scheduler_is_one_line_within_the_timeout(sweep_files, tmp_path):
    """A worker and a sweep's client give up after the timeout (made short
    here) with one line, and no log line from distributed unless -v; no
    half-made client is left to time out at exit, and no results file made."""
    pytest.importorskip("distributed")
    env = {**os.environ, "PYTHONPATH": str(HOST)}
    unreachable = "tcp://127.0.0.1:1"
    sweep = ["sweep", "run", str(sweep_files["toml"]), "--db", str(tmp_path / "s.db")]
    commands = {
        "worker": ["worker", "--scheduler", unreachable],
        "worker -v": ["-v", "worker", "--scheduler", unreachable],
        "sweep run": [*sweep, "--scheduler", unreachable],
        "sweep run, unset": [*sweep, "--scheduler", ""],  # no client made at all
    }
    start = time.monotonic()
    procs = {
        name: subprocess.Popen(
            [sys.executable, "-c", SHORT_TIMEOUT, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        for name, args in commands.items()
    }
    done = {name: p.communicate(timeout=120) for name, p in procs.items()}
    # imports and the worker's kernel first, then the timeout; not 30 s more
    assert time.monotonic() - start < PATIENCE + 25
    for name, proc in procs.items():
        err = done[name][1]
        assert proc.returncode == 2, (name, err)
        last = err.strip().splitlines()[-1]
        assert last.startswith(
            "error: --scheduler is empty"
            if name.endswith("unset")
            else f"error: cannot reach the Dask scheduler at {unreachable}"
        ), (name, err)
        assert "Traceback" not in err and "Exception ignored" not in err, err
        if name != "worker -v":
            assert err.strip().splitlines() == [last], (name, err)
    assert "distributed.worker - INFO" in done["worker -v"][1]
    assert not (tmp_path / "s.db").exists()  # the scheduler first, then the file


def test_show_heatmap_of_a_file_of_several_runs_needs_a_run_id(
    sweep_files, tmp_path, capsys
):
    good, heat = sweep_files["files"]["good"], tmp_path / "heat.png"
    refused(capsys, ["show", good, "--heatmap", heat], good, "--run-id", "2 runs")
    assert not heat.exists()
    args = ["show", good, "--heatmap", heat, "--run-id", sweep_files["qd"]]
    code, _, err = run_cli(capsys, *args)
    assert code == 0 and heat.read_bytes()[:4] == b"\x89PNG", err


@pytest.mark.parametrize(
    "text, value",
    [
        ("12", 12),
        (" 7 ", 7),
        ("0", 0),
        ("9" * 19, int("9" * 19)),
        ("9" * 20, None),
        ("１２", None),
        ("０", None),
        ("٣", None),
        ("²", None),
        ("-1", None),
        ("+1", None),
        ("1_000", None),
        ("0x1", None),
        ("", None),
    ],
)
def test_a_typed_whole_number_is_ascii_digits(text, value):
    assert typed_whole(text) == value


@pytest.mark.parametrize("typed", ["²", "１２", "０", "٣"])
def test_replay_and_record_refuse_other_scripts_digits(
    sweep_files, tmp_path, capsys, typed
):
    good, qd, paper = (sweep_files[k] for k in ("files", "qd", "paper"))
    good = good["good"]
    for args, needle in (
        (["replay", good, "--run-id", qd, "--elite", typed], "--elite"),
        (["replay", good, "--run-id", paper, "--generation", typed], "--generation"),
        (
            ["record", good, "--run-id", paper, "--generation", "1", "--index", typed],
            "--index",
        ),
    ):
        out = tmp_path / "out.html" if args[0] == "replay" else tmp_path / "out.npz"
        refused(capsys, [*args, "--out", out], good, needle, repr(typed)[1:-1])
        assert not out.exists()


def test_replay_elite_beyond_the_grid_is_one_line(sweep_files, tmp_path, capsys):
    good, out = sweep_files["files"]["good"], tmp_path / "e.html"
    args = ["replay", good, "--run-id", sweep_files["qd"], "--out", out]
    refused(capsys, [*args, "--elite", "5000"], good, "grid has cells 0..399 only")
    assert not out.exists()


@pytest.mark.parametrize(
    "name, command",
    [
        ("elite-beyond-grid", ["show", "{db}", "--run-id", "{qd}"]),
        (
            "elite-beyond-grid",
            ["show", "{db}", "--run-id", "{qd}", "--heatmap", "{out}.png"],
        ),
        ("elite-beyond-grid", ["replay", "{db}", "--run-id", "{qd}", "--elite", "0"]),
        (
            "elite-beyond-grid",
            ["replay", "{db}", "--run-id", "{qd}", "--elite", "knees=0.5"],
        ),
        ("elite-beyond-grid", ["sweep", "report", "{db}", "--out", "{out}"]),
        ("score-not-a-number", ["sweep", "report", "{db}", "--out", "{out}"]),
        (
            "score-not-a-number",
            ["export", "{db}", "--table", "runs", "--out", "{out}.csv"],
        ),
        (
            "score-not-a-number",
            ["export", "{db}", "--table", "cells", "--out", "{out}.csv"],
        ),
        ("score-not-a-number", ["plot", "{db}", "--out", "{out}.png"]),
    ],
)
def test_readers_of_a_damaged_value_say_it_in_one_line(
    sweep_files, tmp_path, capsys, name, command
):
    """The elite beyond the grid and the damaged score, as the page says
    them: one line naming the file and the run, nothing written."""
    db = tmp_path / "damaged.db"
    shutil.copyfile(sweep_files["files"][name], db)
    out = tmp_path / "out"
    run_id = sweep_files["qd"] if name == "elite-beyond-grid" else sweep_files["paper"]
    args = [a.format(db=db, qd=sweep_files["qd"], out=out) for a in command]
    if args[0] == "replay":
        args += ["--out", f"{out}.html"]
    needle = sweep_files["needles"][name]
    refused(capsys, args, db, str(db), run_id, needle, seconds=30)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["damaged.db"]
