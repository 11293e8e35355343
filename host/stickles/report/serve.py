"""`stickles serve PATH` (and `stickles sweep serve`): a live page of a
results file, read while it is written (or after), on 127.0.0.1 by default;
another address than loopback only with `allow_remote` (anyone reaching it
reads the page, and each replay route re-simulates a generation on this
machine). The page shows a file holding several sweeps (or sweeps and runs
outside them) as a list, each sweep's page and each run's page from it; a
file of one sweep opens on its page, a lone run's `run.db` on the run's.

Routes (ROUTES), and nothing else (GET and HEAD only; no file is served by
path):

    /                        the page (dashboard.html: its script, which draws
                             the figures as SVG, and style inline; no network
                             beyond these routes)
    /index.json              the file's sweeps and its runs outside any
                             (stickles.report.board.file_index)
    /data.json?sweep=S&since=C
                             sweep S's page: `stickles sweep status --json`'s
                             object, the cells' best so far, the cells' mean
                             best by generation with its 95% interval (those
                             with a run updated since the cursor C), Figure
                             7's panels, where the time went, the figures'
                             version and, given a claims file, the claims'
                             table (stickles.report.live)
    /runs.json?sweep=S&since=C&after=K&limit=N
                             a page of the runs updated since C, with their
                             best by generation (stickles.report.board)
    /run/RUN.json?from=G     one run: its row, its generations from G on
    /figure7.png             the faceted Figure 7 of the finished runs
    /summary.png             the summary figure of the finished runs
    /qd.png                  coverage and QD score by evaluations of the
                             finished quality-diversity runs, every cell's
    /archive/N.png           the N-th such cell's archive heatmap (all its
                             seeds merged; data.json's `archives` names them)
    /run-archive/RUN.png     a quality-diversity run's archive heatmap
    /replay/RUN/GEN          the replay page of run RUN's generation GEN best
    /favicon.ico             nothing (204), for the browsers that ask

(`sweep=S` may be left out where the file holds one sweep, or the server
was given one; the figures' routes take it too.) Every request opens the
file read-only anew, so the page follows the file to its end and on to
another file put in its place (data.json's `file` changes, and the page
says so); a file that is not (or no longer) a results file is an error line
on the page. The figures are drawn once per number of finished runs. Every
request is answered: what cannot be shown is a 404 with one `error:` line
as its body, and a failure while building an answer a 500 with one such
line (also written on stderr), never a dropped connection.
"""

import http.server
import ipaddress
import json
import os
import re
import socket
import sys
import threading
import urllib.parse
from collections.abc import Callable
from dataclasses import astuple
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np

from ..claims.parse import load_claims
from ..config import Setup
from ..errors import StickleError
from ..figures.facets import facet_figure
from ..figures.summary import summary_figure
from ..measures import atlas
from ..ranges import check_option
from ..replay.from_run import run_scenes
from ..replay.page import page_html
from ..results.lock import live_holder
from ..results.records import StoredRun
from ..results.store import Store, open_store, store_path
from ..sweep.store import SweepRecord, one_sweep, sweeps
from .archives import archive_cells, heatmap, progress, run_heatmap
from .board import (
    PAGE_ROWS,
    best_cells,
    cell_bands,
    cursor,
    figure7_layout,
    file_index,
    plain,
    run_view,
    runs_page,
    time_split,
)
from .live import LiveClaims
from .results import progress_cells, stored_runs
from .status import status_of

PAGE = Path(__file__).with_name("dashboard.html")
HOST = "127.0.0.1"
PORT = 8765
LOOPBACK_NAMES = ("localhost",)


def _count(query: dict[str, str], name: str, default: int) -> int:
    text = query.get(name)
    if text is None:
        return default
    if not text.isdigit() or len(text) > 9:
        raise StickleError(f"{name}={text!r}: give a whole number")
    return int(text)


class Dashboard:
    """What the routes show of results file `db` (sweep: the sweep the page
    opens, for a file holding several; claims: a claims file, whose verdicts
    the page shows)."""

    def __init__(
        self, db: Path, sweep: str | None = None, claims: str | Path | None = None
    ):
        self.db, self.sweep = db, sweep
        self.claims = None if claims is None else LiveClaims(load_claims(claims))
        self._figures: dict[str, tuple[tuple, bytes]] = {}
        self._lock = threading.Lock()
        self._cache: dict = {}
        self._planned: dict = {}  # each sweep's planned cells (results.stored_runs)
        self._archives: tuple[tuple, list] = ((), [])
        with open_store(db) as store:  # refused now, with one line, if not one
            sweeps(store)  # nor one whose sweeps cannot be read
            if sweep is not None:
                one_sweep(store, sweep)

    def _open(self, sweep: str | None = None) -> tuple[Store, SweepRecord]:
        store = open_store(self.db)
        try:
            return store, one_sweep(store, sweep or self.sweep)
        except BaseException:
            store.close()
            raise

    def _file(self) -> str:
        """The file's identity (device and inode): another once it is
        replaced ("" while there is none; reading it then says why)."""
        try:
            st = os.stat(store_path(self.db))
        except (OSError, StickleError):
            return ""
        return f"{st.st_dev}:{st.st_ino}"

    def index(self) -> dict[str, Any]:
        """The file's sweeps and its runs outside any sweep
        (stickles.report.board.file_index), the sweep to open first and the
        writer."""
        try:
            file = self._file()
            with open_store(self.db) as store:
                out = file_index(store, stored_runs(store, None))
            writer = status_of(self.db, self._cache)["writer"]
        except StickleError as e:
            return {"error": str(e)}
        return {"error": None, "file": file, "open": self.sweep, "writer": writer} | out

    def data(self, query: dict[str, str] | None = None) -> dict[str, Any]:
        """A sweep's page (query: `sweep`, its name; `since`, the previous
        poll's cursor, for the cells' bands changed since)."""
        query = query or {}
        since, mark = query.get("since", ""), cursor()  # before it reads
        try:
            file = self._file()
            status = status_of(self.db, self._cache)
            store, record = self._open(query.get("sweep"))
            with store:
                runs = stored_runs(store, record, self._planned)
                finished = [r for r in runs if r.info.status == "done"]
                archives = self._archive_cells(store, record, finished)
                live = self.claims
                claims = live.view(store, record, runs) if live is not None else None
        except StickleError as e:
            return {"error": str(e)}
        return {
            "error": None,
            "file": file,
            "status": status,
            "sweep": record.name,
            "sweep_id": record.sweep_id,
            "cursor": mark,
            "cells": best_cells(record, runs),
            "bands": cell_bands(record, runs, since),
            "figure7": None if since else figure7_layout(record),
            "time": time_split(runs),
            "figures": f"{record.sweep_id}-{len(finished)}",
            "archives": [c.label for c in archives],
            "claims": claims,
        }

    def _archive_cells(self, store: Store, record: SweepRecord, done: list) -> list:
        """archives.archive_cells of the finished runs, read again only when
        they change."""
        key = (record.sweep_id, tuple(r.run_id for r in done))
        with self._lock:
            if self._archives[0] != key:
                self._archives = key, archive_cells(store, record.sweep_id, done)
            return self._archives[1]

    def runs(self, query: dict[str, str]) -> dict[str, Any]:
        """A page of runs (board.runs_page) of the sweep `sweep` (every run,
        for a file with no sweep)."""
        limit = _count(query, "limit", PAGE_ROWS)
        with open_store(self.db) as store:
            name = query.get("sweep") or self.sweep
            some = name is not None or bool(sweeps(store))
            record = one_sweep(store, name) if some else None
            runs = stored_runs(store, record, self._planned)
        since, after = query.get("since", ""), query.get("after", "")
        return runs_page(runs, store.path, since, after, limit)

    def run(self, run_id: str, query: dict[str, str]) -> dict[str, Any]:
        """Run `run_id`'s page (board.run_view) and the file's writer (None:
        none); the query's `from`: the first generation to send."""
        with open_store(self.db) as store:
            if not store.has_run(run_id):
                raise StickleError(f"{self.db}: no run {run_id!r}")
            info = store.run(run_id)
            rows = [astuple(g)[1:] for g in store.generations(run_id)]
            table = {run_id: np.array(rows, dtype=np.float64)} if rows else {}
            view = run_view(
                store, StoredRun.of(info, {}, table), _count(query, "from", 0)
            )
        holder = live_holder(store_path(self.db))
        return {"error": None, "file": self._file(), "writer": holder} | view

    def run_heatmap(self, run_id: str) -> bytes:
        """A quality-diversity run's archive heatmap as PNG bytes."""
        with open_store(self.db) as store:
            if not store.has_run(run_id):
                raise StickleError(f"{self.db}: no run {run_id!r}")
            info = store.run(run_id)
            setup = Setup.from_json(info.config, f"{store.path}: run {run_id}")
            if not atlas.is_qd(setup):
                raise StickleError(f"run {run_id} keeps no archive")
            fig = run_heatmap(store, run_id, setup)
        buf = BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()

    def figure(self, name: str, sweep: str | None = None) -> bytes:
        """figure7, summary, qd or archive-N of sweep `sweep` (the one the
        page opens: None) as PNG bytes, drawn again only when the finished
        runs change."""
        store, record = self._open(sweep)
        with store:
            runs = [r for r in stored_runs(store, record) if r.info.status == "done"]
            qd = (
                []
                if name in ("figure7", "summary")
                else archive_cells(store, record.sweep_id, runs)
            )
        i = int(name.split("-")[1]) if name.startswith("archive-") else 0
        if name == "qd" and not qd:
            raise StickleError(
                f"sweep {record.name}: no finished quality-diversity run, so no "
                "archive to draw"
            )
        if name.startswith("archive-") and i >= len(qd):
            raise StickleError(f"no archive {i}: the finished runs have {len(qd)}")
        key = (record.sweep_id, tuple(r.run_id for r in runs))
        slot = f"{name}@{record.sweep_id}"
        with self._lock:
            cached = self._figures.get(slot)
            if cached is not None and cached[0] == key:
                return cached[1]
            title = f"{record.name}: "
            if name == "figure7":
                curves = [(r.cell, r.best) for r in runs]
                fig = facet_figure(record.spec.axes, curves, "best", title)
            elif name == "qd":
                fig = progress(qd)
            elif name.startswith("archive-"):
                fig = heatmap(qd[i])
            else:
                cells = progress_cells(record, runs)
                fig = summary_figure(
                    record.spec.axes, [(c.cell, c.stats) for c in cells], title
                )
            buf = BytesIO()
            fig.savefig(buf, format="png")
            self._figures[slot] = (key, buf.getvalue())
            return self._figures[slot][1]

    def replay(self, run_id: str, gen: int) -> str:
        with open_store(self.db) as store:
            if not store.has_run(run_id):
                raise StickleError(f"{self.db}: no run {run_id!r}")
            written = [g.gen for g in store.generations(run_id)]
        if gen not in written:
            held = f"{written[0]}..{written[-1]}" if written else "none yet"
            raise StickleError(
                f"{self.db}: run {run_id} has no generation {gen} (written: {held})"
            )
        setup, scenes, _ = run_scenes(self.db, str(gen), 1, run_id)
        title = f"stickles replay: run {run_id[:8]}, generation {gen}"
        return page_html(scenes, setup.world, setup.body, title)


CSP = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
    "img-src 'self'; connect-src 'self'"
)


TEXT = "text/plain; charset=utf-8"


def one_line(text: str) -> bytes:
    """An error's text as one line of UTF-8 (its line breaks as spaces)."""
    return " ".join(text.splitlines()).encode()


HTML = "text/html; charset=utf-8"
PNG = "image/png"
JSON = "application/json"
Answer = tuple[int, str, bytes]  # (status, content type, body)
Query = dict[str, str]  # a query string's parameters, the last value of each
FIELDS = {
    "n": "[0-9]{1,4}",
    "run": "[0-9a-f]{1,64}",
    "qdrun": "[0-9a-f]{1,64}",  # a quality-diversity run's
    "gen": "[0-9]{1,9}",
}


def _json(value: dict[str, Any]) -> Answer:
    return 200, JSON, json.dumps(plain(value), allow_nan=False).encode()


def _figure(name: str) -> Callable[..., Answer]:
    """The route of figure `name` of the sweep the query names."""
    return lambda b, q: (200, PNG, b.figure(name, sweep=q.get("sweep")))


ROUTES: dict[str, Callable[..., Answer]] = {
    "/": lambda b, q: (200, HTML, PAGE.read_bytes()),
    "/index.json": lambda b, q: _json(b.index()),
    "/data.json": lambda b, q: _json(b.data(q)),
    "/runs.json": lambda b, q: _json(b.runs(q)),
    "/run/{run}.json": lambda b, q, run: _json(b.run(run, q)),
    "/figure7.png": _figure("figure7"),
    "/summary.png": _figure("summary"),
    "/qd.png": _figure("qd"),
    "/archive/{n}.png": lambda b, q, n: _figure(f"archive-{int(n)}")(b, q),
    "/run-archive/{qdrun}.png": lambda b, q, qdrun: (200, PNG, b.run_heatmap(qdrun)),
    "/replay/{run}/{gen}": lambda b, q, run, gen: (
        200,
        HTML,
        b.replay(run, int(gen)).encode(),
    ),
    "/favicon.ico": lambda b, q: (204, "image/x-icon", b""),
}


def route_pattern(route: str) -> re.Pattern:
    """The paths a key of ROUTES answers: each {FIELD} one of FIELDS."""
    return re.compile(
        re.sub(
            r"\\\{(\w+)\\\}",
            lambda m: f"(?P<{m[1]}>{FIELDS[m[1]]})",
            re.escape(route),
        )
    )


PATTERNS = {route: route_pattern(route) for route in ROUTES}


def answer(board: Dashboard, path: str, query: Query | None = None) -> Answer:
    """(status, content type, body) of a GET of `path` (a route of ROUTES,
    its fields given to its function as text, with the query's parameters);
    a StickleError when what it names cannot be shown."""
    for route, pattern in PATTERNS.items():
        if m := pattern.fullmatch(path):
            return ROUTES[route](board, query or {}, **m.groupdict())
    return 404, TEXT, one_line(f"error: no such page: {path}")


def parameters(text: str) -> dict[str, str]:
    """A query string's parameters, the last value of each (blank ones
    kept); one too long is refused."""
    if len(text) > 2000:
        raise StickleError("the query is too long")
    return dict(urllib.parse.parse_qsl(text, keep_blank_values=True))


def handler(board: Dashboard) -> type[http.server.BaseHTTPRequestHandler]:
    class Handler(http.server.BaseHTTPRequestHandler):
        server_version = "stickles"

        def log_message(self, format: str, *args) -> None:
            pass

        def _send(self, code: int, kind: str, body: bytes) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("Content-Security-Policy", CSP)
            self.send_header("X-Content-Type-Options", "nosniff")
            self.end_headers()
            if self.command != "HEAD":
                try:
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the browser went on (a figure replaced, a tab closed)

        def do_HEAD(self) -> None:
            self.do_GET()

        def do_GET(self) -> None:
            parts = urllib.parse.urlsplit(self.path)
            path = parts.path
            try:
                code, kind, body = answer(board, path, parameters(parts.query))
            except StickleError as e:
                code, kind, body = 404, TEXT, one_line(f"error: {e}")
            except Exception as e:  # a failure of its own: said, not dropped
                line = one_line(f"error: {path}: {type(e).__name__}: {e}")
                print(line.decode(), file=sys.stderr, flush=True)
                code, kind, body = 500, TEXT, line
            self._send(code, kind, body)

    return Handler


def is_loopback(host: str) -> bool:
    """Whether `host` names this machine only (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class _Server6(http.server.ThreadingHTTPServer):
    address_family = socket.AF_INET6


def make_server(
    db: Path,
    host: str = HOST,
    port: int = PORT,
    sweep: str | None = None,
    claims: str | Path | None = None,
    allow_remote: bool = False,
) -> http.server.ThreadingHTTPServer:
    """The dashboard's server (not yet serving); refuses, with one line, a
    port outside 0..65535, a host other than loopback unless
    `allow_remote`, a file that is not a sweep's results file, a bad claims
    file (a path or a shipped name) or an address it cannot take."""
    check_option("--port", port)
    if not allow_remote and not is_loopback(host):
        raise StickleError(
            f"--host {host!r} is not this machine's loopback: anyone reaching it "
            "would read the page, and each replay link re-simulates a run on "
            "this machine; give --allow-remote to serve it there"
        )
    board = Dashboard(db, sweep, claims)
    kind = _Server6 if ":" in host else http.server.ThreadingHTTPServer
    try:
        server = kind((host, port), handler(board))
    except OSError as e:
        why = e.strerror or str(e)
        raise StickleError(f"cannot serve on {host}:{port}: {why}") from None
    except (ValueError, OverflowError) as e:
        raise StickleError(f"cannot serve on {host!r}:{port}: {e}") from None
    server.daemon_threads = True
    return server
